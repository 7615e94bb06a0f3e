// `sinter campaign run|plan|status|verify|prune`, `sinter query|export|plot`, and the internal
// children `campaign run-one` / `campaign make-packing` the engine starts.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "sinter/campaign/export.hpp"
#include "sinter/campaign/plot.hpp"
#include "sinter/campaign/scheduler.hpp"
#include "sinter/campaign/shard.hpp"
#include "sinter/campaign/store.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/campaign/worker.hpp"

namespace fs = std::filesystem;
using namespace sinter::campaign;

namespace sinter::app {

namespace {

std::string ago(double seconds) {
  if (!(seconds >= 0)) return "?";
  return seconds < 120 ? fmt::format("{:.0f} s ago", seconds) : fmt::format("{:.0f} min ago", seconds / 60);
}

std::string axes_text(const std::string& axes_json) {
  auto j = nlohmann::json::parse(axes_json, nullptr, false);
  if (!j.is_object()) return axes_json;
  std::string s;
  for (auto it = j.begin(); it != j.end(); ++it)
    s += (s.empty() ? "" : " ") + it.key() + "=" +
         (it.value().is_string() ? it.value().get<std::string>() : it.value().dump());
  return s;
}

int print_status(const std::string& db_path, const std::string& only_study) {
  Db db = Db::open(db_path, OpenMode::read_only);
  Store store(std::move(db));
  auto& d = store.db();
  return d.read([&] {
    std::printf("db: %s\n", db_path.c_str());
    int shown = 0;
    for (const auto& study : store.studies()) {
      const std::string& name = study.name;
      if (!only_study.empty() && name != only_study) continue;
      ++shown;
      const StatusCounts counts = store.counts(name);
      // ETA on as many slots as are busy now (the engine's job count is not stored).
      const auto eta = store.eta_s(name, static_cast<int>(std::max(1L, counts.running)));
      std::printf("study %s (%s): %s%s\n", name.c_str(), study.path.c_str(), status_text(counts).c_str(),
                  eta ? fmt::format("  ETA {}", fmt_duration(*eta)).c_str() : "");
      for (const auto& r : store.unfinished_runs(name)) {
        if (r.status == "running")
          std::printf("  running %s  %s  attempt %lld  t=%.4g s  density %.4f  Z %.3f  heartbeat %s\n",
                      short_id(r.run_id).c_str(), axes_text(r.axes).c_str(),
                      static_cast<long long>(r.attempts), r.progress_t_s, r.progress_density,
                      r.progress_mean_z, ago(r.heartbeat_age_s).c_str());
        else
          std::printf("  %-11s %s  %s  attempt %lld  %s: %s\n", r.status.c_str(),
                      short_id(r.run_id).c_str(), axes_text(r.axes).c_str(),
                      static_cast<long long>(r.attempts), r.failure_class.c_str(),
                      r.failure_message.c_str());
      }
    }
    if (shown == 0)
      throw InputError(only_study.empty() ? db_path + ": no study recorded yet"
                                          : db_path + ": no study named '" + only_study + "'");
    return 0;
  });
}

// A submitted campaign: each shard from its published copy, the jobs from squeue (no sacct).
void print_shard_status(const std::string& manifest_path) {
  auto m = nlohmann::json::parse(read_text_file(manifest_path), nullptr, false);
  if (!m.is_object() || !m.contains("shard"))
    throw InputError(manifest_path + ": not a sinter campaign manifest");
  const std::string study = m.value("study", std::string());
  std::string array_id, merge_id;
  const fs::path jobs = fs::path(manifest_path).parent_path() / "jobs.json";
  if (fs::exists(jobs)) {
    auto j = nlohmann::json::parse(read_text_file(jobs.string()), nullptr, false);
    if (j.is_object()) {
      array_id = j.value("array_job_id", std::string());
      merge_id = j.value("merge_job_id", std::string());
    }
  }
  QueueState q = array_id.empty() ? QueueState{} : squeue_state(array_id, merge_id);
  std::printf("campaign %s: %zu shards, %ld runs; array job %s, merge job %s\n",
              fs::path(manifest_path).parent_path().c_str(), m["shard"].size(),
              m.value("runs", 0L), array_id.empty() ? "(not submitted)" : array_id.c_str(),
              merge_id.empty() ? "-" : merge_id.c_str());
  if (!q.error.empty()) std::printf("  queue unknown (%s)\n", q.error.c_str());
  StatusCounts all;
  for (const auto& sh : m["shard"]) {
    const std::string idx = std::to_string(sh.value("index", -1));
    const long expected = static_cast<long>(sh.value("runs", nlohmann::json::array()).size());
    std::string queue = array_id.empty() || !q.error.empty() ? "" :
                        q.tasks.count(idx) ? "  slurm " + q.tasks[idx] : "  slurm: not in queue";
    std::optional<PublishedShard> p;
    try {
      p = read_published_shard(sh.value("db", std::string()), study);
    } catch (const std::exception& e) {
      std::printf("  shard %s: %s%s\n", idx.c_str(), e.what(), queue.c_str());
      continue;
    }
    if (!p) {
      std::printf("  shard %s: %ld runs, not published yet%s\n", idx.c_str(), expected, queue.c_str());
      all.total += expected;
      all.queued += expected;
      continue;
    }
    std::printf("  shard %s: %s  (published %s, #%ld)%s\n", idx.c_str(), status_text(p->counts).c_str(),
                p->published_at.c_str(), p->publish_seq, queue.c_str());
    all.total += p->counts.total, all.done += p->counts.done, all.running += p->counts.running;
    all.failed += p->counts.failed, all.queued += p->counts.queued, all.interrupted += p->counts.interrupted;
  }
  std::printf("  all shards: %s%s\n", status_text(all).c_str(),
              q.tasks.count("merge") ? ("; merge job " + q.tasks["merge"]).c_str() : "");
}

}  // namespace

void register_campaign(CLI::App& app) {
  auto* camp = app.add_subcommand("campaign", "Parameter studies: run, plan, status, verify, prune, submit (SLURM), merge");
  camp->require_subcommand(1);

  // ---- campaign run
  {
    auto o = std::make_shared<CampaignOptions>();
    auto* c = camp->add_subcommand("run", "Run (or resume) every run of a study that is not done");
    c->add_option("study", o->study_path, "Study JSON file")->required();
    c->add_option("--db", o->db_path, "SQLite store (default results/<study>.db)");
    c->add_option("--jobs,-j", o->jobs, "Concurrent runs (default: cores / threads per run)");
    c->add_option("--threads-per-run", o->threads_per_run, "Threads of each run")->check(CLI::PositiveNumber);
    c->add_flag("--widen-tail", o->widen_tail,
                "The last task to start takes every idle thread (its results then differ from a "
                "one-thread run in the last bits)");
    c->add_option("--timeout-s", o->timeout_s, "Per-attempt time limit, s (0: none)")->check(CLI::NonNegativeNumber);
    c->add_option("--workdir", o->workdir, "Packings and checkpoints (default <db>.work, recorded in the db)");
    c->add_option("--checkpoint-s", o->checkpoint_s, "Checkpoint interval of each run, s")->check(CLI::PositiveNumber);
    c->add_option("--max-attempts", o->max_attempts, "Attempts for retryable failures")->check(CLI::PositiveNumber);
    c->add_flag("--retry-failed", o->retry_failed, "Re-queue failed runs of the study");
    c->add_flag("--quiet,-q", o->quiet, "No progress output");
    c->add_option("--shard", o->shard, "Only shard I of N (I/N, from 0): a shard db on --scratch, "
                                       "published to <db>.campaign/shards (docs/slurm.md)");
    c->add_option("--scratch", o->scratch, "Node-local directory of the shard db (default $TMPDIR, else /tmp)");
    c->add_option("--publish-s", o->publish_s, "Shard: publish at least this often, s")->check(CLI::PositiveNumber);
    c->callback([o] {
      if (o->shard.empty() && !o->scratch.empty())
        throw InputError("campaign run: --scratch is for --shard I/N only");
      if (!o->shard.empty() && !o->workdir.empty())
        throw InputError("campaign run: --workdir does not go with --shard (the shard's work "
                         "directory is beside its db on --scratch)");
      auto rep = run_campaign(*o);
      if (rep.exit_code() != 0) throw CLI::RuntimeError(rep.exit_code());
    });
  }
  // ---- campaign submit
  {
    auto o = std::make_shared<SubmitOptions>();
    auto slurm = std::make_shared<bool>(false);
    auto* c = camp->add_subcommand("submit", "Run a study as a SLURM job array of shards and a merge job");
    c->add_option("study", o->study_path, "Study JSON file")->required();
    c->add_flag("--slurm", *slurm, "Submit to SLURM (the only scheduler so far)")->required();
    c->add_option("--shards", o->shards, "Array tasks, each running one shard of the runs")->required();
    c->add_option("--db", o->db_path, "Merged SQLite store (default results/<study>.db); the "
                                      "campaign directory <db>.campaign goes beside it");
    c->add_option("--max-parallel", o->max_parallel, "Array tasks running at once (--array=...%K)")
        ->check(CLI::PositiveNumber);
    c->add_option("--partition", o->partition, "SLURM partition");
    c->add_option("--time", o->time_limit, "Time limit of each task (sbatch --time)");
    c->add_option("--cpus-per-task", o->cpus_per_task, "Cores of each task (= its concurrent runs)")
        ->check(CLI::PositiveNumber);
    c->add_option("--sbatch-arg", o->sbatch_args, "Extra sbatch argument (repeatable), e.g. --sbatch-arg=--account=X")
        ->allow_extra_args(false);
    c->add_option("--sinter", o->sinter_binary, "The sinter executable the jobs run (default this one)");
    c->add_flag("--dry-run", o->dry_run, "Write the scripts and print the sbatch commands; submit nothing");
    c->callback([o, slurm] {  // owns `slurm`: CLI11 writes into it after this scope has ended
      auto r = submit_campaign(*o);
      auto cmd = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& a : v) s += (s.empty() ? "" : " ") + a;
        return s;
      };
      std::printf("manifest: %s\narray script: %s\nmerge script: %s\n", r.plan.manifest_path.c_str(),
                  r.plan.array_script.c_str(), r.plan.merge_script.c_str());
      if (o->dry_run) {
        std::printf("dry run, would run:\n  %s\n  %s\n", cmd(r.plan.array_command).c_str(),
                    cmd(r.plan.merge_command).c_str());
        return;
      }
      std::printf("submitted: array job %s (%d shards), merge job %s (afterany:%s)\n",
                  r.array_job_id.c_str(), o->shards, r.merge_job_id.c_str(), r.array_job_id.c_str());
    });
  }
  // ---- campaign merge
  {
    auto o = std::make_shared<MergeOptions>();
    auto* c = camp->add_subcommand("merge", "Merge shard databases into one (idempotent, keyed by run id)");
    c->add_option("--db", o->db_path, "The merged SQLite store (created when missing)")->required();
    c->add_option("shards", o->shards, "Shard databases");
    c->add_option("--manifest", o->manifest, "The shards of a submitted campaign (<db>.campaign/manifest.json)");
    c->add_option("--scratch", o->scratch, "Merge on a copy in this local directory, then publish it "
                                           "over --db (for a --db on a network filesystem)");
    c->add_flag("--allow-missing", o->allow_missing, "Merge the shards that exist; exit 3 if some are missing");
    c->callback([o] {
      auto r = merge_shards(*o);
      long conflicts = 0;
      for (const auto& [path, m] : r.merged) {
        std::printf("%s: %ld runs added, %ld replaced by a further copy, %ld unchanged, %ld kept "
                    "(newer here), %ld conflicts; %ld packings added\n",
                    path.c_str(), m.runs_added, m.runs_replaced, m.runs_unchanged, m.runs_kept,
                    m.conflicts, m.packings_added + m.packings_replaced);
        for (const auto& n : m.notes) std::printf("  note: %s\n", n.c_str());
        for (const auto& id : m.conflict_runs)
          std::printf("  conflict: run %s arrived done with another result; the one in %s is kept, "
                      "the other is in the merge_conflicts view\n", short_id(id).c_str(), o->db_path.c_str());
        conflicts += m.conflicts;
      }
      for (const auto& m : r.missing) std::printf("missing: %s (not merged)\n", m.c_str());
      std::printf("%s: content sha256 %s\n", o->db_path.c_str(), r.content_sha256.c_str());
      if (!r.missing.empty()) throw CLI::RuntimeError(3);
      if (conflicts > 0) throw CLI::RuntimeError(4);
    });
  }
  // ---- campaign plan
  {
    auto path = std::make_shared<std::string>();
    auto* c = camp->add_subcommand("plan", "Validate a study and list its runs (writes nothing)");
    c->add_option("study", *path, "Study JSON file")->required();
    c->callback([path] {
      Study s = load_study(*path);
      std::printf("%s", format_plan_table(s).c_str());
      std::printf("study %s: %zu runs, %zu packings; default db %s\n", s.name.c_str(),
                  s.runs.size(), s.packings.size(), default_db_path(s).c_str());
    });
  }
  // ---- campaign status
  {
    auto study = std::make_shared<std::string>();
    auto db = std::make_shared<std::string>();
    auto* c = camp->add_subcommand("status", "Progress of a campaign (safe while it runs)");
    c->add_option("study", *study, "Study JSON file (selects the study and its default db)");
    c->add_option("--db", *db, "SQLite store");
    c->callback([study, db] {
      std::string name, path = *db;
      if (!study->empty()) {
        Study s = load_study(*study);
        name = s.name;
        if (path.empty()) path = default_db_path(s);
      }
      if (path.empty()) throw InputError("campaign status: give a STUDY file or --db PATH");
      const fs::path manifest = fs::path(campaign_dir(path)) / "manifest.json";
      const bool submitted = fs::exists(manifest);
      if (submitted) print_shard_status(manifest.string());
      if (!submitted || fs::exists(path)) print_status(path, name);
    });
  }
  // ---- campaign verify
  {
    auto study = std::make_shared<std::string>();
    auto db = std::make_shared<std::string>();
    auto* c = camp->add_subcommand("verify", "Integrity check, and every done run has its curve and summary");
    c->add_option("study", *study, "Study JSON file (selects its default db)");
    c->add_option("--db", *db, "SQLite store");
    c->callback([study, db] {
      std::string path = *db;
      if (path.empty() && !study->empty()) path = default_db_path(load_study(*study));
      if (path.empty()) throw InputError("campaign verify: give --db PATH or a STUDY file");
      Store store(Db::open(path, OpenMode::read_only));
      auto problems = store.verify();
      const long done = store.done_runs();
      for (const auto& p : problems) std::printf("%s: %s\n", path.c_str(), p.c_str());
      if (!problems.empty()) throw CLI::RuntimeError(1);
      std::printf("%s: ok (integrity_check ok; %ld done runs, each with curve, summary and provenance)\n",
                  path.c_str(), done);
    });
  }
  // ---- campaign prune
  {
    auto db = std::make_shared<std::string>();
    auto study = std::make_shared<std::string>();
    auto* c = camp->add_subcommand(
        "prune", "Forget a study (--study) and delete the unfinished runs and packings no study needs");
    c->add_option("--db", *db, "SQLite store")->required();
    c->add_option("--study", *study, "Study name to forget first (its done runs are kept)");
    c->callback([db, study] {
      if (!fs::is_regular_file(*db)) throw InputError(*db + ": no such database file");
      Store store(Db::open(*db, OpenMode::read_write));
      const auto recorded = store.meta("workdir");
      const auto pruned = store.prune(*study);
      // Their checkpoints and packing files go only after the db no longer refers to them.
      if (recorded) {
        fs::path wd = *recorded;
        if (wd.is_relative()) wd = fs::absolute(*db).parent_path() / wd;
        std::error_code ec;
        for (const auto& id : pruned.runs) fs::remove_all(wd / "runs" / id, ec);
        for (const auto& id : pruned.packings)
          for (const char* ext : {".json", ".sinp", ".stderr.log"})
            fs::remove(wd / "packings" / (id + ext), ec);
      }
      if (!study->empty()) std::printf("%s: forgot study %s\n", db->c_str(), study->c_str());
      std::printf("%s: deleted %zu unfinished runs and %zu unfinished packings that no study needs; "
                  "%ld done runs belong to no study (kept)\n",
                  db->c_str(), pruned.runs.size(), pruned.packings.size(), pruned.done_runs_kept);
    });
  }
  // ---- internal children
  {
    auto o = std::make_shared<RunOneOptions>();
    auto* c = camp->add_subcommand("run-one", "Internal: one run as a child of the engine");
    c->group("");
    c->add_option("--params", o->params_path)->required();
    c->add_option("--packing", o->packing_path)->required();
    c->add_option("--dir", o->dir)->required();
    c->add_option("--threads", o->threads);
    c->add_option("--checkpoint-s", o->checkpoint_s);
    c->callback([o] {
      int rc = run_one(*o);
      std::fflush(nullptr);
      if (rc != 0) throw CLI::RuntimeError(rc);
    });
  }
  {
    auto o = std::make_shared<MakePackingOptions>();
    auto* c = camp->add_subcommand("make-packing", "Internal: one packing as a child of the engine");
    c->group("");
    c->add_option("--params", o->params_path)->required();
    c->add_option("--out", o->out_path)->required();
    c->add_option("--threads", o->threads);
    c->callback([o] {
      int rc = make_packing(*o);
      std::fflush(nullptr);
      if (rc != 0) throw CLI::RuntimeError(rc);
    });
  }
  // ---- query
  {
    auto db = std::make_shared<std::string>();
    auto sql = std::make_shared<std::string>();
    auto csv = std::make_shared<bool>(false);
    auto* c = app.add_subcommand("query", "Read-only SQL on a campaign store (views: runs, curves, "
                                          "summaries, provenance, packings, attempts, axes, studies)");
    c->add_option("db", *db, "SQLite store")->required();
    c->add_option("sql", *sql, "SQL statement")->required();
    c->add_flag("--csv", *csv, "CSV instead of tab-separated output");
    c->callback([db, sql, csv] {
      run_query(*db, *sql, std::cout, *csv ? QueryFormat::csv : QueryFormat::tsv);
      std::cout.flush();
    });
  }
  // ---- export
  {
    // One struct owned by the callback: CLI11 writes into these after this scope has ended.
    struct ExportOptions {
      std::string db, format = "csv", out = "results";
      std::vector<std::string> views;
    };
    auto o = std::make_shared<ExportOptions>();
    auto* c = app.add_subcommand("export", "Export the views of a campaign store");
    c->add_option("db", o->db, "SQLite store")->required();
    c->add_option("--format", o->format, "Output format")->check(CLI::IsMember({"csv"}));
    c->add_option("--out", o->out, "Output directory");
    c->add_option("--views", o->views, "Views to export (default: all documented)")->delimiter(',');
    c->callback([o] {
      for (const auto& f : export_csv(o->db, o->out, o->views)) std::printf("%s\n", f.c_str());
    });
  }
  // ---- plot
  {
    auto o = std::make_shared<PlotOptions>();
    auto* c = app.add_subcommand("plot", "PNG figures (density vs time, mean Z vs density) with gnuplot");
    c->add_option("db", o->db_path, "SQLite store")->required();
    c->add_option("--out", o->out_dir, "Output directory");
    c->add_option("--study", o->study, "Only this study");
    c->callback([o] {
      for (const auto& f : plot_campaign(*o)) std::printf("%s\n", f.c_str());
    });
  }
}

}  // namespace sinter::app
