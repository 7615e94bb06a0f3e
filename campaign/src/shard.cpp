// Shards: assignment of runs, node-local shard dbs and their published copies, and the files
// of `sinter campaign submit` (docs/slurm.md).
#include "sinter/campaign/shard.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "sinter/campaign/scheduler.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/configuration.hpp"

namespace fs = std::filesystem;

namespace sinter::campaign {

std::string ShardSpec::label() const { return fmt::format("{}/{}", index, count); }
std::string ShardSpec::file_stem() const { return fmt::format("shard-{:03}-of-{:03}", index, count); }

ShardSpec parse_shard_spec(const std::string& text) {
  auto bad = [&](const std::string& why) {
    throw InputError(fmt::format("--shard {}: {}", text.empty() ? "''" : text, why));
  };
  const auto slash = text.find('/');
  auto digits = [](const std::string& s) {
    return !s.empty() && s.size() <= 6 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (slash == std::string::npos || !digits(text.substr(0, slash)) || !digits(text.substr(slash + 1)))
    bad("expected INDEX/COUNT, e.g. 0/4 (shards are numbered from 0, like SLURM_ARRAY_TASK_ID "
        "with --array=0-3)");
  ShardSpec s;
  s.index = std::stoi(text.substr(0, slash));
  s.count = std::stoi(text.substr(slash + 1));
  if (s.count < 1 || s.count > kMaxShards) bad(fmt::format("COUNT must be 1..{}", kMaxShards));
  if (s.index >= s.count)
    bad(fmt::format("INDEX {} is out of range 0..{} (shards are numbered from 0)", s.index, s.count - 1));
  return s;
}

double expected_cost(const RunSpec& r) {
  const auto& pp = r.packing.params;
  const double n = pp.is_object() ? pp.value("n_particles", 1.0) : 1.0;
  const std::string distribution = pp.is_object() ? pp.value("distribution", std::string("mono")) : "mono";
  const bool explicit_scheme = r.params.is_object() && r.params.value("scheme", std::string()) == "explicit";
  // The engine's built-in rates, not the store's measured ones: the assignment must follow from
  // the study alone.
  return n * builtin_seconds_per_particle(false, distribution) * (explicit_scheme ? 3.0 : 1.0);
}

std::vector<int> assign_shards(const Study& s, int count) {
  if (count < 1) throw InputError("shards: the count must be at least 1");
  // Items: the runs of one packing (or single runs when packings are fewer than shards).
  std::map<std::string, std::size_t> group_of;
  std::vector<std::vector<std::size_t>> items;
  const bool by_packing = static_cast<int>(s.packings.size()) >= count;
  for (std::size_t i = 0; i < s.runs.size(); ++i) {
    if (!by_packing) {
      items.push_back({i});
      continue;
    }
    auto [it, fresh] = group_of.emplace(s.runs[i].packing.id, items.size());
    if (fresh) items.emplace_back();
    items[it->second].push_back(i);
  }
  std::vector<double> cost(items.size(), 0.0);
  for (std::size_t k = 0; k < items.size(); ++k)
    for (auto i : items[k]) cost[k] += expected_cost(s.runs[i]);
  std::vector<std::size_t> order(items.size());
  std::iota(order.begin(), order.end(), 0);
  // Largest first; ties by first ordinal, so the result depends on the study alone.
  std::stable_sort(order.begin(), order.end(), [&](auto a, auto b) { return cost[a] > cost[b]; });
  std::vector<double> load(static_cast<std::size_t>(count), 0.0);
  std::vector<int> shard(s.runs.size(), 0);
  for (auto k : order) {
    const auto target = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    load[target] += cost[k];
    for (auto i : items[k]) shard[i] = static_cast<int>(target);
  }
  return shard;
}

Study shard_study(const Study& s, const std::vector<int>& assignment, int index) {
  Study out = s;
  out.runs.clear();
  out.packings.clear();
  std::set<std::string> packings;
  for (std::size_t i = 0; i < s.runs.size(); ++i) {
    if (assignment.at(i) != index) continue;
    out.runs.push_back(s.runs[i]);
    if (packings.insert(s.runs[i].packing.id).second) out.packings.push_back(s.runs[i].packing);
  }
  return out;
}

std::string campaign_dir(const std::string& db_path) {
  fs::path p = db_path;
  return (p.parent_path() / (p.stem().string() + ".campaign")).string();
}

ShardPaths shard_paths(const std::string& campaign_dir, const std::string& scratch,
                       const std::string& study, const ShardSpec& shard) {
  std::string base = scratch;
  if (base.empty()) {
    const char* t = std::getenv("TMPDIR");
    base = t && *t ? t : "/tmp";
  }
  ShardPaths p;
  const std::string stem = shard.file_stem();
  p.local_dir = fs::absolute(fs::path(base) / fmt::format("sinter-{}-{}", study, stem));
  p.local_db = p.local_dir / (stem + ".db");
  p.local_work = p.local_dir / (stem + ".work");
  const fs::path shared = fs::absolute(fs::path(campaign_dir) / "shards");
  p.published_db = shared / (stem + ".db");
  p.published_work = shared / (stem + ".work");
  return p;
}

namespace {

std::string now_iso_utc() {
  std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

long publish_seq(Store& s) {
  auto v = s.meta("publish_seq");
  return v ? std::stol(*v) : 0;
}

// Copies `from` to `to` through a temporary file and a rename; keeps the modification time, so
// that an unchanged file is not copied again.
void copy_atomic(const fs::path& from, const fs::path& to) {
  fs::create_directories(to.parent_path());
  const fs::path tmp = to.parent_path() / fmt::format(".{}.tmp-{}", to.filename().string(), getpid());
  fs::copy_file(from, tmp, fs::copy_options::overwrite_existing);
  fs::last_write_time(tmp, fs::last_write_time(from));
  fs::rename(tmp, to);
}

bool same_file_state(const fs::path& a, const fs::path& b) {
  std::error_code ec1, ec2;
  return fs::exists(b) && fs::file_size(a, ec1) == fs::file_size(b, ec2) && !ec1 && !ec2 &&
         fs::last_write_time(a) == fs::last_write_time(b);
}

// Copies the packings and the checkpoints of `runs` (empty: all) from one work dir to another.
void copy_work(const fs::path& from, const fs::path& to, const std::set<std::string>* skip_runs) {
  if (fs::is_directory(from / "packings"))
    for (const auto& e : fs::directory_iterator(from / "packings"))
      if (e.path().extension() == ".sinp" && !same_file_state(e.path(), to / "packings" / e.path().filename()))
        copy_atomic(e.path(), to / "packings" / e.path().filename());
  if (fs::is_directory(from / "runs"))
    for (const auto& e : fs::directory_iterator(from / "runs")) {
      const std::string id = e.path().filename().string();
      const fs::path ck = e.path() / "checkpoint";
      if ((skip_runs && skip_runs->count(id)) || !fs::is_regular_file(ck)) continue;
      if (!same_file_state(ck, to / "runs" / id / "checkpoint")) copy_atomic(ck, to / "runs" / id / "checkpoint");
    }
}

Store open_checked(const fs::path& db, const std::string& what) {
  Store s(Db::open(db.string(), OpenMode::read_only));
  auto problems = s.quick_check();
  if (!problems.empty())
    throw InputError(fmt::format("{}: {} is damaged (quick_check: {})", db.string(), what, problems.front()));
  return s;
}

}  // namespace

long check_published_shard(const ShardPaths& p, const ShardSpec& shard, const std::string& study_sha256) {
  if (!fs::exists(p.published_db)) return -1;
  long pub_seq = 0;
  {
    Store pub = open_checked(p.published_db, "the published shard");
    const auto label = pub.meta("shard"), sha = pub.meta("shard_study_sha256");
    if (label && *label != shard.label())
      throw InputError(fmt::format("{}: is shard {}, not {}", p.published_db.string(), *label, shard.label()));
    if (sha && *sha != study_sha256)
      throw InputError(fmt::format(
          "{}: was made from another version of the study file (sha256 {}, this one {}): run "
          "ids would differ; merge or remove the old shards first",
          p.published_db.string(), short_id(*sha), short_id(study_sha256)));
    pub_seq = publish_seq(pub);
  }
  return pub_seq;
}

std::string restore_shard(const ShardPaths& p, const ShardSpec& shard, const std::string& study_sha256) {
  const long pub_seq = check_published_shard(p, shard, study_sha256);
  if (pub_seq < 0) return "no published copy yet: starting the shard";
  long local_seq = -1;
  if (fs::exists(p.local_db)) {
    try {
      Store local = open_checked(p.local_db, "the local shard");
      local_seq = publish_seq(local);
    } catch (const InputError& e) {
      std::fprintf(stderr, "warning: %s; using the published copy\n", e.what());
    }
  }
  if (local_seq >= pub_seq)
    return fmt::format("the local shard db (publish {}) is as new as the published one ({}): kept",
                       local_seq, pub_seq);
  for (const char* ext : {"", "-wal", "-shm"}) fs::remove(p.local_db.string() + ext);
  fs::create_directories(p.local_dir);
  copy_database(p.published_db.string(), p.local_db.string());
  copy_work(p.published_work, p.local_work, nullptr);
  return fmt::format("restored from the published copy {} (publish {})", p.published_db.string(), pub_seq);
}

void publish_shard(Store& store, const ShardPaths& p) {
  store.set_meta("publish_seq", std::to_string(publish_seq(store) + 1));
  store.set_meta("published_at", now_iso_utc());
  std::set<std::string> done;
  {
    auto st = store.db().prepare("SELECT id FROM task WHERE kind = 'run' AND status IN ('done','failed')");
    while (st.step()) done.insert(st.text(0));
  }
  fs::create_directories(p.published_db.parent_path());
  copy_work(p.local_work, p.published_work, &done);
  store.publish_to(p.published_db.string());
  std::error_code ec;
  for (const auto& id : done) fs::remove_all(p.published_work / "runs" / id, ec);
}

std::optional<PublishedShard> read_published_shard(const fs::path& db, const std::string& study) {
  if (!fs::exists(db)) return std::nullopt;
  Store s(Db::open(db.string(), OpenMode::read_only));
  PublishedShard out;
  out.counts = s.counts(study);
  out.published_at = s.meta("published_at").value_or("?");
  out.publish_seq = publish_seq(s);
  return out;
}

namespace {

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string self_exe_path() {
  std::error_code ec;
  auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the sinter executable (/proc/self/exe)");
  return p.string();
}

}  // namespace

SubmitPlan prepare_submit(const SubmitOptions& o) {
  Study study = load_study(o.study_path);  // a bad study stops here, before any file
  if (o.shards < 1 || o.shards > kMaxShards)
    throw InputError(fmt::format("--shards {}: must be 1..{}", o.shards, kMaxShards));
  if (o.max_parallel < 0) throw InputError("--max-parallel: must be positive");
  if (o.cpus_per_task < 1) throw InputError("--cpus-per-task: must be positive");
  // They go into #SBATCH lines of the script: one token, nothing that could end the line.
  for (const auto& [flag, v] : {std::pair<const char*, const std::string&>{"--partition", o.partition},
                                {"--time", o.time_limit}})
    if (!std::all_of(v.begin(), v.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || std::strchr("_-.:,+", c); }))
      throw InputError(fmt::format("{} '{}': only letters, digits and _-.:,+ are allowed", flag, v));
  const std::string db = fs::absolute(o.db_path.empty() ? default_db_path(study) : o.db_path).lexically_normal().string();
  SubmitPlan plan;
  plan.campaign_dir = campaign_dir(db);
  const fs::path dir = plan.campaign_dir;
  plan.manifest_path = (dir / "manifest.json").string();
  plan.array_script = (dir / "array.sbatch").string();
  plan.merge_script = (dir / "merge.sbatch").string();
  const std::string study_abs = fs::absolute(o.study_path).lexically_normal().string();
  const std::string exe = o.sinter_binary.empty() ? self_exe_path() : fs::absolute(o.sinter_binary).string();

  if (fs::exists(plan.manifest_path)) {
    // A resubmission continues the same shards; another shard count would move runs between
    // shards while their published copies still hold them.
    auto old = nlohmann::json::parse(read_text_file(plan.manifest_path), nullptr, false);
    if (!old.is_object())
      throw InputError(plan.manifest_path + ": not a readable manifest (remove it to start over)");
    if (old.value("shards", 0) != o.shards)
      throw InputError(fmt::format("{}: this campaign was submitted with --shards {}; submit it "
                                   "again with the same count (or merge, then remove {})",
                                   plan.manifest_path, old.value("shards", 0), plan.campaign_dir));
    if (old.value("study_sha256", std::string()) != study.file_sha256)
      throw InputError(fmt::format("{}: was written for another version of {} (sha256 {}); merge "
                                   "the old shards and remove {} first",
                                   plan.manifest_path, o.study_path,
                                   short_id(old.value("study_sha256", std::string())), plan.campaign_dir));
  }

  const auto assignment = assign_shards(study, o.shards);
  nlohmann::json manifest = {{"study", study.name},       {"study_path", study_abs},
                             {"study_sha256", study.file_sha256}, {"db", db},
                             {"shards", o.shards},        {"sinter", exe},
                             {"runs", study.runs.size()}, {"shard", nlohmann::json::array()}};
  for (int k = 0; k < o.shards; ++k) {
    ShardSpec sp{k, o.shards};
    nlohmann::json runs = nlohmann::json::array();
    double cost = 0;
    for (std::size_t i = 0; i < study.runs.size(); ++i)
      if (assignment[i] == k) runs.push_back(study.runs[i].id), cost += expected_cost(study.runs[i]);
    manifest["shard"].push_back({{"index", k}, {"db", (dir / "shards" / (sp.file_stem() + ".db")).string()},
                                 {"expected_cost", cost}, {"runs", runs}});
  }

  const std::string name = "sinter-" + study.name;
  std::string common;
  if (!o.partition.empty()) common += "#SBATCH --partition=" + o.partition + "\n";
  if (!o.time_limit.empty()) common += "#SBATCH --time=" + o.time_limit + "\n";
  std::string array = fmt::format(
      "#!/bin/bash\n"
      "# sinter campaign submit: shard ${{SLURM_ARRAY_TASK_ID}} of {shards} of study {study}.\n"
      "# Each task writes its shard db on node-local scratch ($TMPDIR) and publishes copies to\n"
      "# {dir}/shards; a requeued task resumes from them (docs/slurm.md).\n"
      "#SBATCH --job-name={name}\n"
      "#SBATCH --array=0-{last}{par}\n"
      "#SBATCH --cpus-per-task={cpus}\n"
      "#SBATCH --output={dir}/logs/shard-%a.log\n"
      "#SBATCH --open-mode=append\n"
      "#SBATCH --requeue\n"
      "#SBATCH --signal=B:TERM@120\n"
      "{common}"
      "set -eu\n"
      "exec {exe} campaign run {study_path} --db {db} --shard \"${{SLURM_ARRAY_TASK_ID}}/{shards}\" "
      "--jobs \"${{SLURM_CPUS_PER_TASK:-1}}\"\n",
      fmt::arg("shards", o.shards), fmt::arg("study", study.name), fmt::arg("dir", dir.string()),
      fmt::arg("name", name), fmt::arg("last", o.shards - 1),
      fmt::arg("par", o.max_parallel > 0 ? fmt::format("%{}", o.max_parallel) : ""),
      fmt::arg("cpus", o.cpus_per_task), fmt::arg("common", common), fmt::arg("exe", shell_quote(exe)),
      fmt::arg("study_path", shell_quote(study_abs)), fmt::arg("db", shell_quote(db)));
  std::string merge = fmt::format(
      "#!/bin/bash\n"
      "# sinter campaign submit: merges the published shards of study {study} into {db}\n"
      "# once the array has ended (afterany: also when some tasks failed).\n"
      "#SBATCH --job-name={name}-merge\n"
      "#SBATCH --output={dir}/logs/merge.log\n"
      "#SBATCH --open-mode=append\n"
      "{common}"
      "set -eu\n"
      "exec {exe} campaign merge --db {qdb} --manifest {manifest} --scratch \"${{TMPDIR:-/tmp}}\"\n",
      fmt::arg("study", study.name), fmt::arg("db", db), fmt::arg("name", name),
      fmt::arg("dir", dir.string()), fmt::arg("common", common), fmt::arg("exe", shell_quote(exe)),
      fmt::arg("qdb", shell_quote(db)), fmt::arg("manifest", shell_quote(plan.manifest_path)));

  plan.array_command = {"sbatch", "--parsable"};
  plan.array_command.insert(plan.array_command.end(), o.sbatch_args.begin(), o.sbatch_args.end());
  plan.array_command.push_back(plan.array_script);
  plan.merge_command = {"sbatch", "--parsable", "--dependency=afterany:{array_job_id}"};
  plan.merge_command.insert(plan.merge_command.end(), o.sbatch_args.begin(), o.sbatch_args.end());
  plan.merge_command.push_back(plan.merge_script);

  fs::create_directories(dir / "logs");
  fs::create_directories(dir / "shards");
  write_file_atomic(plan.manifest_path, manifest.dump(2) + "\n");
  write_file_atomic(plan.array_script, array);
  write_file_atomic(plan.merge_script, merge);
  return plan;
}

namespace {

// Runs argv (no shell), returns the exit code and captures stdout (and stderr into `err`).
int run_capture(const std::vector<std::string>& argv, std::string& out, std::string& err) {
  std::string cmd;
  for (const auto& a : argv) cmd += (cmd.empty() ? "" : " ") + shell_quote(a);
  const fs::path errf = fs::temp_directory_path() / fmt::format("sinter-cmd-{}.err", getpid());
  cmd += " 2>" + shell_quote(errf.string());
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + argv.front());
  char buf[4096];
  out.clear();
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  int st = pclose(p);
  std::ifstream f(errf);
  err.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  std::error_code ec;
  fs::remove(errf, ec);
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128;
}

std::string first_line(std::string s) {
  auto nl = s.find('\n');
  if (nl != std::string::npos) s.resize(nl);
  return s;
}

}  // namespace

bool on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  for (std::string d; std::getline(dirs, d, ':');)
    if (!d.empty() && ::access((fs::path(d) / program).c_str(), X_OK) == 0) return true;
  return false;
}

SubmitResult submit_campaign(const SubmitOptions& o) {
  if (!o.dry_run && !on_path("sbatch"))
    throw InputError("campaign submit: sbatch is not on PATH (run it on a SLURM login node, or "
                     "use --dry-run to write the scripts only)");
  SubmitResult r;
  r.plan = prepare_submit(o);
  if (o.dry_run) return r;
  std::string out, err;
  if (run_capture(r.plan.array_command, out, err) != 0)
    throw std::runtime_error(fmt::format("sbatch {} failed: {}", r.plan.array_script, first_line(err)));
  r.array_job_id = first_line(out).substr(0, first_line(out).find(';'));  // "id;cluster"
  std::vector<std::string> merge = r.plan.merge_command;
  for (auto& a : merge)
    if (auto k = a.find("{array_job_id}"); k != std::string::npos) a.replace(k, 14, r.array_job_id);
  if (run_capture(merge, out, err) != 0)
    throw std::runtime_error(fmt::format("the array is job {}, but sbatch {} failed: {} (merge by "
                                         "hand: sinter campaign merge --manifest {})",
                                         r.array_job_id, r.plan.merge_script, first_line(err),
                                         r.plan.manifest_path));
  r.merge_job_id = first_line(out).substr(0, first_line(out).find(';'));
  nlohmann::json jobs = {{"array_job_id", r.array_job_id}, {"merge_job_id", r.merge_job_id},
                         {"submitted_at", now_iso_utc()}};
  write_file_atomic((fs::path(r.plan.campaign_dir) / "jobs.json").string(), jobs.dump(2) + "\n");
  return r;
}

MergeResult merge_shards(const MergeOptions& o) {
  if (o.db_path.empty()) throw InputError("campaign merge: give --db PATH (the merged database)");
  std::vector<std::string> shards;
  if (!o.manifest.empty()) {
    auto m = nlohmann::json::parse(read_text_file(o.manifest), nullptr, false);
    if (!m.is_object() || !m.contains("shard") || !m["shard"].is_array())
      throw InputError(o.manifest + ": not a sinter campaign manifest (no \"shard\" list)");
    for (const auto& e : m["shard"]) shards.push_back(e.value("db", std::string()));
  }
  shards.insert(shards.end(), o.shards.begin(), o.shards.end());
  if (shards.empty()) throw InputError("campaign merge: no shard databases given (SHARD.db... or --manifest)");
  MergeResult res;
  std::vector<std::string> present;
  for (const auto& s : shards) (fs::exists(s) ? present : res.missing).push_back(s);
  if (!res.missing.empty() && !o.allow_missing) {
    std::string list;
    for (const auto& s : res.missing) list += "\n  " + s;
    throw InputError(fmt::format("campaign merge: {} of {} shard databases do not exist (their "
                                 "tasks have not published yet, or failed before their first "
                                 "run: see the logs beside them); nothing was merged. Merge the "
                                 "others with --allow-missing:{}",
                                 res.missing.size(), shards.size(), list));
  }
  // Every shard is checked before the first write: a bad one changes nothing.
  for (const auto& s : present) open_checked(s, "the shard database");
  const fs::path target = fs::absolute(o.db_path);
  const fs::path final_dir = target.parent_path();
  if (!fs::is_directory(final_dir))
    throw InputError(fmt::format("{}: the directory {} does not exist", o.db_path, final_dir.string()));
  fs::path work_db = target, scratch_dir;
  if (!o.scratch.empty()) {
    if (fs::exists(target)) {
      if (fs::exists(target.string() + "-wal"))
        throw InputError(fmt::format("{}: has a -wal file (an engine has it open, or did not close "
                                     "it): merge into it without --scratch", o.db_path));
      open_checked(target, "the merged database");
    }
    scratch_dir = fs::absolute(fs::path(o.scratch) / fmt::format("sinter-merge-{}", getpid()));
    fs::remove_all(scratch_dir);
    fs::create_directories(scratch_dir);
    work_db = scratch_dir / target.filename();
    if (fs::exists(target)) copy_database(target.string(), work_db.string());
  }
  try {
    Store store(Db::open(work_db.string(), OpenMode::read_write));
    for (const auto& s : present) res.merged.emplace_back(s, store.merge_shard(s, final_dir.string()));
    res.content_sha256 = store.content_sha256();
    if (!scratch_dir.empty()) store.publish_to(target.string());
  } catch (...) {
    std::error_code ec;
    if (!scratch_dir.empty()) fs::remove_all(scratch_dir, ec);
    throw;
  }
  std::error_code ec;
  if (!scratch_dir.empty()) fs::remove_all(scratch_dir, ec);
  return res;
}

QueueState squeue_state(const std::string& array_job_id, const std::string& merge_job_id) {
  QueueState q;
  std::string out, err;
  int rc = 0;
  try {
    // The whole queue, filtered here: `squeue -j` fails for a job that has left it.
    rc = run_capture({"squeue", "-h", "-r", "-o", "%i|%T"}, out, err);
  } catch (const std::exception& e) {
    q.error = e.what();
    return q;
  }
  if (rc != 0) {
    q.error = "squeue: " + first_line(err.empty() ? out : err);
    return q;
  }
  std::istringstream lines(out);
  for (std::string line; std::getline(lines, line);) {
    const auto bar = line.find('|');
    if (bar == std::string::npos) continue;
    const std::string id = line.substr(0, bar), state = line.substr(bar + 1);
    if (!array_job_id.empty() && id.rfind(array_job_id + "_", 0) == 0)
      q.tasks[id.substr(array_job_id.size() + 1)] = state;
    else if (!merge_job_id.empty() && id == merge_job_id)
      q.tasks["merge"] = state;
  }
  return q;
}

}  // namespace sinter::campaign
