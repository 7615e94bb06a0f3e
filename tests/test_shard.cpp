// Shards (issue 13, docs/slurm.md): the shard spec, the assignment of runs, publishing a
// consistent copy, resuming a shard from what it published, and the idempotent merge.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>

#include "sinter/campaign/shard.hpp"
#include "sinter/campaign/study.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign;
using namespace sinter::campaign::testing;
using sinter::InputError;

namespace {

// Two setups of different size (150 and 300 particles), so that costs differ.
std::string mixed_study_json(const std::string& name) {
  return R"({"name": ")" + name + R"(", "seed": 5,
  "setups": {"a": {"n_particles": 150, "distribution": "mono", "density": 0.556, "median_radius_nm": 75},
             "b": {"n_particles": 300, "distribution": "mono", "density": 0.556, "median_radius_nm": 75}},
  "axes": {"setup": ["a", "b"], "z0": [4, 5, 6], "variant": ["variable_z", "constant_z8"]},
  "replicates": 2,
  "base": {"temperature": {"start_C": 1150, "segments": [{"ramp_K_per_min": 25, "to_C": 1350}, {"hold_s": 0}]},
           "scheme": "quasi_static", "stop": {"density": 0.6, "time_s": 3600, "steps": 5000}}})";
}

std::vector<std::string> shard_args(const std::string& study, const std::string& db,
                                    const std::string& shard, const std::string& scratch) {
  return {"campaign", "run", study, "--db", db, "--shard", shard, "--scratch", scratch,
          "--jobs", "2", "--checkpoint-s", "0.2", "-q"};
}

// What a run computed (summary and curve without wall times), per run id.
std::map<std::string, std::string> results(const std::string& db_path) {
  Db db = Db::open(db_path, OpenMode::read_only);
  std::map<std::string, std::string> out;
  auto st = db.prepare(
      "SELECT s.run_id, s.final_density, s.final_mean_z, s.final_time_s, s.steps, "
      "(SELECT group_concat(printf('%.17g %.17g %.17g', t_s, density, mean_z), ';') FROM "
      "(SELECT * FROM curves c WHERE c.run_id = s.run_id ORDER BY seq)) FROM summaries s");
  while (st.step())
    out[st.text(0)] = st.text(1) + " " + st.text(2) + " " + st.text(3) + " " + st.text(4) + " " + st.text(5);
  return out;
}

std::string content(const std::string& db) {
  Store s(Db::open(db, OpenMode::read_only));
  return s.content_sha256();
}

}  // namespace

TEST(Shard, SpecIsParsedAndBadSpecsAreNamed) {
  auto s = parse_shard_spec("3/4");
  EXPECT_EQ(s.index, 3);
  EXPECT_EQ(s.count, 4);
  EXPECT_EQ(s.label(), "3/4");
  EXPECT_EQ(s.file_stem(), "shard-003-of-004");
  for (const std::string bad : {"4/4", "-1/4", "1/0", "a/b", "1", "", "1/4/", " 1/4", "0/100000"}) {
    try {
      parse_shard_spec(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--shard"), std::string::npos) << e.what();
    }
  }
}

TEST(Shard, AssignmentIsDeterministicBalancedAndKeepsPackingsTogether) {
  const Study s = load_study_text(mixed_study_json("mixed"), "mixed.json");
  ASSERT_EQ(s.runs.size(), 24u);
  ASSERT_EQ(s.packings.size(), 12u);
  for (int n : {1, 2, 3, 5, 12, 13, 24, 30}) {
    const auto a = assign_shards(s, n);
    EXPECT_EQ(a, assign_shards(load_study_text(mixed_study_json("mixed"), "again.json"), n));
    std::vector<double> load(static_cast<std::size_t>(n), 0.0);
    double biggest = 0;
    std::map<std::string, std::set<int>> shards_of_packing;
    for (std::size_t i = 0; i < s.runs.size(); ++i) {
      ASSERT_GE(a[i], 0);
      ASSERT_LT(a[i], n);
      load[static_cast<std::size_t>(a[i])] += expected_cost(s.runs[i]);
      shards_of_packing[s.runs[i].packing.id].insert(a[i]);
    }
    // Greedy onto the least loaded: the spread is at most one item (a packing's runs, or a run).
    const bool by_packing = n <= 12;
    for (const auto& p : s.packings) {
      double c = 0;
      for (const auto& r : s.runs)
        if (r.packing.id == p.id) c += by_packing ? expected_cost(r) : 0;
      biggest = std::max(biggest, c);
    }
    if (!by_packing)
      for (const auto& r : s.runs) biggest = std::max(biggest, expected_cost(r));
    const auto [lo, hi] = std::minmax_element(load.begin(), load.end());
    if (n <= 24) {
      EXPECT_LE(*hi - *lo, biggest) << n << " shards";
    }
    if (by_packing) {
      for (const auto& [id, set] : shards_of_packing) EXPECT_EQ(set.size(), 1u) << n << " shards";
    }
    // The shard studies partition the runs, with their full-study ordinals.
    std::size_t total = 0;
    for (int k = 0; k < n; ++k) {
      Study sub = shard_study(s, a, k);
      total += sub.runs.size();
      for (const auto& r : sub.runs) EXPECT_EQ(s.runs[static_cast<std::size_t>(r.ordinal)].id, r.id);
    }
    EXPECT_EQ(total, s.runs.size());
  }
  // A log-normal run costs more than a mono-sized one of the same size, explicit more than quasi-static.
  RunSpec mono, logn, expl;
  mono.packing.params = {{"n_particles", 100}, {"distribution", "mono"}};
  logn.packing.params = {{"n_particles", 100}, {"distribution", "lognormal"}};
  expl = mono;
  expl.params = {{"scheme", "explicit"}};
  EXPECT_GT(expected_cost(logn), 2 * expected_cost(mono));
  EXPECT_GT(expected_cost(expl), 2 * expected_cost(mono));
  // Costs differ, so balance is not "equal run counts": 2 shards get 12 runs of equal cost.
  const auto a2 = assign_shards(s, 2);
  double l0 = 0, l1 = 0;
  for (std::size_t i = 0; i < s.runs.size(); ++i) (a2[i] ? l1 : l0) += expected_cost(s.runs[i]);
  EXPECT_DOUBLE_EQ(l0, l1);
}

TEST(Shard, PublishedCopyIsConsistentAndReadableWithoutWal) {
  TempDir t("publish");
  const std::string db = t.file("a.db"), copy = t.file("pub/a.db");
  fs::create_directories(t.path / "pub");
  Store s(Db::open(db, OpenMode::read_write));
  s.register_study(load_study_text(mixed_study_json("p"), "p.json"));
  s.publish_to(copy);
  s.publish_to(copy);  // over an existing copy
  EXPECT_EQ(content(copy), s.content_sha256());
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open_v2(copy.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(h, "PRAGMA journal_mode", -1, &st, nullptr);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "delete");
  sqlite3_finalize(st);
  sqlite3_close(h);
  for (const auto& e : fs::directory_iterator(t.path / "pub"))
    EXPECT_EQ(e.path().filename(), "a.db") << "left behind: " << e.path();
}

// Two shards run, published, merged: the same results as one local campaign, every run done
// once; merging again, or in another order, changes nothing.
TEST(Shard, ShardsMergeIntoTheSameResultsAsOneCampaignAndMergeIsIdempotent) {
  TempDir t("merge");
  const std::string study = t.file("m.json"), db = t.file("m.db"), scratch = t.file("scratch");
  write_text(study, tiny_study_json("m", 1, 0.62, 0.004));
  fs::create_directories(scratch);
  for (const char* sh : {"0/2", "1/2"}) {
    auto r = run_sinter(shard_args(study, db, sh, scratch), t.path);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  EXPECT_FALSE(fs::exists(db)) << "a shard engine must not write the merged db";
  const fs::path shards = t.path / "m.campaign" / "shards";
  const std::string s0 = (shards / "shard-000-of-002.db").string(), s1 = (shards / "shard-001-of-002.db").string();
  ASSERT_TRUE(fs::exists(s0) && fs::exists(s1));
  {
    Db a = Db::open(s0, OpenMode::read_only), b = Db::open(s1, OpenMode::read_only);
    EXPECT_EQ(scalar(a, "SELECT count(*) FROM runs WHERE status = 'done'") +
                  scalar(b, "SELECT count(*) FROM runs WHERE status = 'done'"), 4);
    EXPECT_EQ(scalar(a, "SELECT count(*) FROM provenance WHERE shard = '0/2'"),
              scalar(a, "SELECT count(*) FROM runs"));
  }
  auto m = run_sinter({"campaign", "merge", "--db", db, s0, s1}, t.path);
  ASSERT_EQ(m.exit_code, 0) << m.err << m.out;
  const std::string first = content(db);
  EXPECT_NE(m.out.find(first), std::string::npos) << m.out;
  {
    Store merged(Db::open(db, OpenMode::read_only));
    EXPECT_TRUE(merged.verify().empty());
    EXPECT_EQ(scalar(merged.db(), "SELECT count(*) FROM runs WHERE status = 'done'"), 4);
    EXPECT_EQ(scalar(merged.db(), "SELECT count(*) FROM (SELECT a.id FROM attempts a JOIN runs r "
                                  "ON r.run_id = a.id WHERE a.outcome = 'done' GROUP BY a.id "
                                  "HAVING count(*) = 1)"), 4);
    // Packing paths are relative to the merged db and lead to the published files.
    auto st = merged.db().prepare("SELECT path FROM packings");
    int n = 0;
    for (; st.step(); ++n) EXPECT_TRUE(fs::exists(t.path / st.text(0))) << st.text(0);
    EXPECT_EQ(n, 2);
  }

  auto again = run_sinter({"campaign", "merge", "--db", db, s1, s0, s0}, t.path);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(content(db), first);
  EXPECT_NE(again.out.find("0 runs added, 0 replaced"), std::string::npos) << again.out;

  // Through --scratch (the merge job's way), into a fresh db: the same content.
  const std::string db2 = t.file("m2.db");
  auto via = run_sinter({"campaign", "merge", "--db", db2, "--scratch", scratch, s1, s0}, t.path);
  ASSERT_EQ(via.exit_code, 0) << via.err;
  EXPECT_EQ(content(db2), first);

  // The same study run locally, unsharded: equal results for every run.
  const std::string local = t.file("local.db");
  auto r = run_sinter({"campaign", "run", study, "--db", local, "-q"}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto want = results(local), got = results(db);
  EXPECT_EQ(want.size(), 4u);
  EXPECT_EQ(got, want);
  Db merged = Db::open(db, OpenMode::read_only);
  EXPECT_EQ(scalar(merged, "SELECT count(DISTINCT shard) FROM provenance"), 2);
}

// A done run that arrives with another result is a conflict: reported, kept aside, the first
// one stays; merging it again adds nothing.
TEST(Shard, DifferentResultsForOneRunAreAConflictKeptAside) {
  TempDir t("conflict");
  const std::string study = t.file("c.json"), db = t.file("c.db"), scratch = t.file("scratch");
  write_text(study, tiny_study_json("c", 1, 0.62, 0.004));
  fs::create_directories(scratch);
  auto r = run_sinter(shard_args(study, db, "0/1", scratch), t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string s0 = (t.path / "c.campaign" / "shards" / "shard-000-of-001.db").string();
  const std::string other = t.file("other.db");
  fs::copy_file(s0, other);
  std::string victim;
  {
    Db d = Db::open(other, OpenMode::read_write);
    auto st = d.prepare("SELECT run_id FROM summaries ORDER BY run_id LIMIT 1");
    ASSERT_TRUE(st.step());
    victim = st.text(0);
    st.reset();
    d.prepare("UPDATE sample SET density = density + 1e-12 WHERE run_id = ? AND seq = 1").bind(1, victim).run();
  }
  ASSERT_EQ(run_sinter({"campaign", "merge", "--db", db, s0}, t.path).exit_code, 0);
  const auto before = results(db);
  auto m = run_sinter({"campaign", "merge", "--db", db, other}, t.path);
  EXPECT_EQ(m.exit_code, 4) << m.out << m.err;
  EXPECT_NE(m.out.find("conflict: run " + short_id(victim)), std::string::npos) << m.out;
  EXPECT_EQ(results(db), before);
  const std::string after = content(db);
  {
    Db d = Db::open(db, OpenMode::read_only);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM merge_conflicts"), 1);
    auto st = d.prepare("SELECT run_id, shard FROM merge_conflicts");
    ASSERT_TRUE(st.step());
    EXPECT_EQ(st.text(0), victim);
    EXPECT_EQ(st.text(1), "0/1");
  }
  EXPECT_EQ(run_sinter({"campaign", "merge", "--db", db, other}, t.path).exit_code, 4);
  EXPECT_EQ(content(db), after);
}

// Bad input names the file and what is wrong, and changes nothing on disk.
TEST(Shard, BadShardsAndSpecsChangeNothing) {
  TempDir t("badmerge");
  const std::string study = t.file("b.json"), db = t.file("b.db");
  write_text(study, tiny_study_json("b", 1, 0.62, 0.004));
  write_text(t.file("garbage.db"), std::string(4096, 'x'));
  const auto before = listing(t.path);
  auto missing = run_sinter({"campaign", "merge", "--db", db, t.file("garbage.db"), t.file("nope.db")}, t.path);
  EXPECT_NE(missing.exit_code, 0);
  EXPECT_NE(missing.err.find(t.file("nope.db")), std::string::npos) << missing.err;
  EXPECT_NE(missing.err.find("nothing was merged"), std::string::npos) << missing.err;
  auto corrupt = run_sinter({"campaign", "merge", "--db", db, t.file("garbage.db")}, t.path);
  EXPECT_NE(corrupt.exit_code, 0);
  EXPECT_NE(corrupt.err.find(t.file("garbage.db")), std::string::npos) << corrupt.err;
  EXPECT_NE(corrupt.err.find("not a readable SQLite database"), std::string::npos) << corrupt.err;
  for (const char* spec : {"2/2", "x", "0/0"}) {
    auto bad = run_sinter({"campaign", "run", study, "--db", db, "--shard", spec, "--scratch", t.file("s")}, t.path);
    EXPECT_NE(bad.exit_code, 0);
    EXPECT_NE(bad.err.find(std::string("--shard ") + spec), std::string::npos) << bad.err;
  }
  auto wd = run_sinter({"campaign", "run", study, "--db", db, "--shard", "0/1", "--workdir", t.file("w")}, t.path);
  EXPECT_NE(wd.exit_code, 0);
  EXPECT_NE(wd.err.find("--workdir does not go with --shard"), std::string::npos) << wd.err;
  EXPECT_EQ(listing(t.path), before);
  // A damaged published copy stops the shard before anything is written.
  fs::create_directories(t.path / "b.campaign" / "shards");
  write_text((t.path / "b.campaign" / "shards" / "shard-000-of-001.db").string(), std::string(4096, 'y'));
  const auto before2 = listing(t.path);
  auto damaged = run_sinter(shard_args(study, db, "0/1", t.file("s")), t.path);
  EXPECT_NE(damaged.exit_code, 0);
  EXPECT_NE(damaged.err.find("shard-000-of-001.db"), std::string::npos) << damaged.err;
  EXPECT_EQ(listing(t.path), before2);
}

// A shard stopped by SIGTERM (SLURM's preemption/requeue) publishes its checkpoints; started
// again on a "new node" (empty scratch), it resumes from them: done runs are not repeated,
// interrupted ones continue.
TEST(Shard, TerminatedShardResumesFromWhatItPublished) {
  TempDir t("requeue");
  const std::string study = t.file("q.json"), db = t.file("q.db");
  // Slow runs (CG 1e-8) so that a running run has checkpointed well before it ends.
  std::string q = tiny_study_json("q", 1, 0.84, 0.0001);
  q.replace(q.find("\"cg_tolerance\": 1e-6"), 20, "\"cg_tolerance\": 1e-8");
  write_text(study, q);
  const fs::path node1 = t.path / "node1", node2 = t.path / "node2";
  fs::create_directories(node1);
  fs::create_directories(node2);
  auto args = shard_args(study, db, "0/1", node1.string());
  args[args.size() - 4] = "1";  // one run at a time: some done, one interrupted, some queued
  args.insert(args.end(), {"--publish-s", "0.3"});  // so that a copy shows a running run
  pid_t engine = spawn_sinter(args, t.file("out1.txt"), t.file("err1.txt"));
  const fs::path pub = t.path / "q.campaign" / "shards" / "shard-000-of-001.db";
  // Wait for the first published finished run and a checkpoint of the next one.
  bool ready = false;
  for (int k = 0; k < 6000 && !ready; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!fs::exists(pub)) continue;
    try {
      Db d = Db::open(pub.string(), OpenMode::read_only);
      ready = scalar(d, "SELECT count(*) FROM runs WHERE status = 'done'") >= 1 &&
              scalar(d, "SELECT count(*) FROM runs WHERE status = 'running'") >= 1;
    } catch (const std::exception&) {
    }
  }
  ASSERT_TRUE(ready) << slurp(t.file("err1.txt"));
  // A second engine on the same shard and node is refused while the first one runs.
  auto second = run_sinter(args, t.path);
  EXPECT_NE(second.exit_code, 0);
  EXPECT_NE(second.err.find("another engine runs this shard here"), std::string::npos) << second.err;
  // Stop once an unfinished run on this node has reported a sample past step 0 (not after a
  // fixed sleep, nor at its first checkpoint: that one is written at step 0 before the first
  // step, and under ASan the stop came before any later one). The checkpoint written at the stop
  // then holds that sample, so the resumed attempt starts from a step > 0.
  const fs::path local_runs = node1 / "sinter-q-shard-000-of-001" / "shard-000-of-001.work" / "runs";
  bool past_step_0 = false;
  for (int k = 0; k < 30000 && !past_step_0; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::error_code ec;
    for (fs::directory_iterator it(local_runs, ec), end; !ec && it != end; it.increment(ec)) {
      const fs::path progress = it->path() / "progress.json";
      if (fs::exists(it->path() / "result.json") || !fs::exists(progress)) continue;
      try {  // written atomically, but it may be replaced between exists() and the read
        past_step_0 = past_step_0 || nlohmann::json::parse(slurp(progress.string())).at("step").get<long>() > 0;
      } catch (const std::exception&) {
      }
    }
  }
  ASSERT_TRUE(past_step_0) << slurp(t.file("err1.txt"));
  kill(engine, SIGTERM);
  int st = wait_status(engine, 120);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp(t.file("err1.txt"));
  long done_before = 0;
  {
    Db d = Db::open(pub.string(), OpenMode::read_only);
    done_before = scalar(d, "SELECT count(*) FROM runs WHERE status = 'done'");
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM runs WHERE status = 'running'"), 0);
    EXPECT_GE(scalar(d, "SELECT count(*) FROM runs WHERE status = 'interrupted'"), 1);
  }
  EXPECT_LT(done_before, 4);
  // An older copy of the shard, for the merge below (beside it: packing paths are relative).
  const fs::path old_copy = pub.parent_path() / "older-copy.db";
  fs::copy_file(pub, old_copy);
  const auto published_ckpts = listing(t.path / "q.campaign" / "shards" / "shard-000-of-001.work" / "runs");
  EXPECT_FALSE(published_ckpts.empty());

  args[8] = node2.string();  // --scratch: another node, nothing local
  args.erase(std::find(args.begin(), args.end(), "-q"));  // to see what it restored
  auto r = run_sinter(args, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("restored from the published copy"), std::string::npos) << r.err;
  Db d = Db::open(pub.string(), OpenMode::read_only);
  EXPECT_EQ(scalar(d, "SELECT count(*) FROM runs WHERE status = 'done'"), 4);
  // Each run finished by exactly one attempt; the interrupted one resumed from a checkpoint.
  EXPECT_EQ(scalar(d, "SELECT count(*) FROM (SELECT a.id FROM attempts a JOIN runs r ON "
                      "r.run_id = a.id WHERE a.outcome = 'done' GROUP BY a.id HAVING count(*) = 1)"), 4);
  EXPECT_GE(scalar(d, "SELECT count(*) FROM attempts WHERE outcome = 'done' AND resumed_from_step > 0"), 1);
  // The runs done before the stop were not started again on the new node.
  long restarted = 0;
  for (const auto& e : fs::directory_iterator(node2 / "sinter-q-shard-000-of-001" / "shard-000-of-001.work" / "runs"))
    restarted += fs::exists(e.path() / "starts.log");
  EXPECT_EQ(restarted, 4 - done_before);
  // Merging the older copy, then the newer one, gives what the newer one alone gives.
  ASSERT_EQ(run_sinter({"campaign", "merge", "--db", t.file("a.db"), old_copy.string()}, t.path).exit_code, 0);
  {
    Db a = Db::open(t.file("a.db"), OpenMode::read_only);
    EXPECT_EQ(scalar(a, "SELECT count(*) FROM runs WHERE status = 'done'"), done_before);
  }
  ASSERT_EQ(run_sinter({"campaign", "merge", "--db", t.file("a.db"), pub.string()}, t.path).exit_code, 0);
  ASSERT_EQ(run_sinter({"campaign", "merge", "--db", t.file("b.db"), pub.string()}, t.path).exit_code, 0);
  EXPECT_EQ(content(t.file("a.db")), content(t.file("b.db")));
  ASSERT_EQ(run_sinter({"campaign", "merge", "--db", t.file("b.db"), old_copy.string()}, t.path).exit_code, 0);
  EXPECT_EQ(content(t.file("a.db")), content(t.file("b.db")));
  // Published checkpoints of runs now done are gone.
  const fs::path left = t.path / "q.campaign" / "shards" / "shard-000-of-001.work" / "runs";
  if (fs::exists(left)) {
    EXPECT_TRUE(fs::is_empty(left)) << *listing(left).begin();
  }
}

// submit --dry-run: manifest (the assignment above), array and merge scripts, the sbatch
// commands printed; a resubmission with another shard count is refused.
TEST(Shard, SubmitDryRunWritesScriptsAndRefusesAnotherShardCount) {
  TempDir t("submit");
  const std::string study = t.file("s.json"), db = t.file("s.db");
  write_text(study, mixed_study_json("s"));
  auto r = run_sinter({"campaign", "submit", study, "--slurm", "--shards", "5", "--db", db,
                       "--max-parallel", "2", "--partition", "short", "--time", "1:00:00",
                       "--sbatch-arg=--account=abc", "--dry-run"}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path dir = t.path / "s.campaign";
  EXPECT_NE(r.out.find("sbatch --parsable --account=abc " + (dir / "array.sbatch").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--dependency=afterany:"), std::string::npos) << r.out;
  const std::string array = slurp((dir / "array.sbatch").string());
  EXPECT_NE(array.find("#SBATCH --array=0-4%2"), std::string::npos) << array;
  EXPECT_NE(array.find("#SBATCH --partition=short"), std::string::npos);
  EXPECT_NE(array.find("#SBATCH --time=1:00:00"), std::string::npos);
  EXPECT_NE(array.find("#SBATCH --requeue"), std::string::npos);
  EXPECT_NE(array.find("--shard \"${SLURM_ARRAY_TASK_ID}/5\""), std::string::npos) << array;
  EXPECT_NE(slurp((dir / "merge.sbatch").string()).find("campaign merge --db"), std::string::npos);
  auto m = nlohmann::json::parse(slurp((dir / "manifest.json").string()));
  const Study s = load_study(study);
  const auto a = assign_shards(s, 5);
  ASSERT_EQ(m["shard"].size(), 5u);
  std::size_t listed = 0;
  for (std::size_t i = 0; i < s.runs.size(); ++i) {
    const auto& ids = m["shard"][static_cast<std::size_t>(a[i])]["runs"];
    listed += std::count(ids.begin(), ids.end(), s.runs[i].id);
  }
  EXPECT_EQ(listed, s.runs.size());
  EXPECT_FALSE(fs::exists(db));
  // status before anything was published: every shard says so.
  auto st = run_sinter({"campaign", "status", "--db", db}, t.path);
  EXPECT_EQ(st.exit_code, 0) << st.err;
  EXPECT_NE(st.out.find("shard 4: "), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("not published yet"), std::string::npos) << st.out;

  write_text(t.file("bad.json"), "{\"name\": 3}");
  const auto before = listing(t.path);
  auto other = run_sinter({"campaign", "submit", study, "--slurm", "--shards", "4", "--db", db, "--dry-run"}, t.path);
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.err.find("--shards 5"), std::string::npos) << other.err;
  auto shard = run_sinter({"campaign", "run", study, "--db", db, "--shard", "0/4", "--scratch", t.file("x")}, t.path);
  EXPECT_NE(shard.exit_code, 0);
  EXPECT_NE(shard.err.find("submitted with 5 shards"), std::string::npos) << shard.err;
  EXPECT_NE(run_sinter({"campaign", "submit", t.file("bad.json"), "--slurm", "--shards", "2", "--dry-run"}, t.path).exit_code, 0);
  auto inject = run_sinter({"campaign", "submit", study, "--slurm", "--shards", "5", "--db", db,
                            "--partition", "a\n#SBATCH --x", "--dry-run"}, t.path);
  EXPECT_NE(inject.exit_code, 0);
  EXPECT_NE(inject.err.find("--partition"), std::string::npos) << inject.err;
  EXPECT_EQ(listing(t.path), before);
}

// --allow-missing merges the shards that exist and names the others (exit 3); status reads the
// published shards and squeue (a stand-in squeue here: the real one is in tests/slurm/).
TEST(Shard, AllowMissingMergesWhatExistsAndStatusReadsSqueue) {
  TempDir t("status");
  const std::string study = t.file("st.json"), db = t.file("st.db"), scratch = t.file("scratch");
  write_text(study, tiny_study_json("st", 1, 0.62, 0.004));
  fs::create_directories(scratch);
  auto sub = run_sinter({"campaign", "submit", study, "--slurm", "--shards", "2", "--db", db, "--dry-run"}, t.path);
  ASSERT_EQ(sub.exit_code, 0) << sub.err;
  auto r = run_sinter(shard_args(study, db, "1/2", scratch), t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string manifest = (t.path / "st.campaign" / "manifest.json").string();
  auto strict = run_sinter({"campaign", "merge", "--db", db, "--manifest", manifest}, t.path);
  EXPECT_NE(strict.exit_code, 0);
  EXPECT_NE(strict.err.find("shard-000-of-002.db"), std::string::npos) << strict.err;
  EXPECT_FALSE(fs::exists(db));
  auto partial = run_sinter({"campaign", "merge", "--db", db, "--manifest", manifest, "--allow-missing"}, t.path);
  EXPECT_EQ(partial.exit_code, 3) << partial.err;
  EXPECT_NE(partial.out.find("missing: " + (t.path / "st.campaign" / "shards" / "shard-000-of-002.db").string()),
            std::string::npos) << partial.out;
  {
    Db d = Db::open(db, OpenMode::read_only);
    EXPECT_EQ(scalar(d, "SELECT count(*) FROM runs WHERE status = 'done'"), 2);
  }
  // A stand-in squeue: the array's task 0 running, the merge job pending, another job.
  const fs::path bin = t.path / "bin";
  fs::create_directories(bin);
  write_text((bin / "squeue").string(), "#!/bin/sh\nprintf '77_0|RUNNING\\n78|PENDING\\n9_0|RUNNING\\n'\n");
  fs::permissions(bin / "squeue", fs::perms::owner_all);
  write_text((t.path / "st.campaign" / "jobs.json").string(), R"({"array_job_id": "77", "merge_job_id": "78"})");
  setenv("PATH", (bin.string() + ":" + std::getenv("PATH")).c_str(), 1);
  auto st = run_sinter({"campaign", "status", "--db", db}, t.path);
  ASSERT_EQ(st.exit_code, 0) << st.err;
  EXPECT_NE(st.out.find("shard 0: 2 runs, not published yet  slurm RUNNING"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("shard 1: done 2/2"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("slurm: not in queue"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("all shards: done 2/4"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("merge job PENDING"), std::string::npos) << st.out;
}
