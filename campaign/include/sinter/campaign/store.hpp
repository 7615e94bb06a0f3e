#pragma once
// The campaign store: one SQLite file in WAL mode. The engine is its only writer; readers
// (`sinter campaign status`, `sinter query`, users' own tools) read the documented views
// (docs/store.md) while a campaign runs.
#include <sqlite3.h>

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sinter/simulation.hpp"
#include "sinter/types.hpp"

namespace sinter::campaign {

struct Study;

// A prepared statement; binds are 1-based like SQLite's, columns 0-based.
class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql, const std::string& where);
  ~Statement();
  Statement(Statement&& o) noexcept;
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, int v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, long long v) { return bind(i, static_cast<std::int64_t>(v)); }
  Statement& bind(int i, double v);  // NaN and infinities are stored as NULL
  Statement& bind(int i, const std::string& v);
  Statement& bind(int i, const char* v) { return bind(i, std::string(v)); }
  Statement& bind_null(int i);
  template <class T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind_null(i);
  }

  bool step();  // true: a row is available
  void reset();
  void run() { while (step()) {} reset(); }

  int columns() const;
  std::string column_name(int c) const;
  bool is_null(int c) const;
  std::int64_t int64(int c) const;
  double real(int c) const;  // NULL -> NaN
  std::string text(int c) const;  // NULL -> ""
  int type(int c) const;

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
  std::string where_;
};

enum class OpenMode { read_only, read_write };

// One connection. Every write transaction is BEGIN IMMEDIATE (`write`), so a writer waits for
// the lock up front (busy timeout) instead of failing halfway with "database is locked".
class Db {
 public:
  Db() = default;
  ~Db();
  Db(Db&& o) noexcept;
  Db& operator=(Db&& o) noexcept;
  Db(const Db&) = delete;
  Db& operator=(const Db&) = delete;

  // read_write creates the file and the schema when missing; read_only never writes (and sets
  // query_only). Throws InputError naming the file for a missing, unwritable, non-SQLite or
  // foreign/newer database, and for a network filesystem (WAL needs local shared memory).
  static Db open(const std::string& path, OpenMode mode);

  sqlite3* handle() const { return db_; }
  const std::string& path() const { return path_; }
  void exec(const std::string& sql);
  Statement prepare(const std::string& sql);
  std::int64_t changes() const;

  // Runs `f` inside BEGIN IMMEDIATE ... COMMIT; rolls back and rethrows on exceptions.
  template <class F>
  auto write(F&& f) -> decltype(f()) {
    begin_immediate();
    try {
      if constexpr (std::is_void_v<decltype(f())>) {
        f();
        commit();
      } else {
        auto r = f();
        commit();
        return r;
      }
    } catch (...) {
      rollback();
      throw;
    }
  }
  // A consistent snapshot for multi-statement reads.
  template <class F>
  auto read(F&& f) -> decltype(f()) {
    exec("BEGIN");
    try {
      if constexpr (std::is_void_v<decltype(f())>) {
        f();
        exec("COMMIT");
      } else {
        auto r = f();
        exec("COMMIT");
        return r;
      }
    } catch (...) {
      rollback();
      throw;
    }
  }

 private:
  void begin_immediate();
  void commit();
  void rollback();
  sqlite3* db_ = nullptr;
  std::string path_;
};

inline constexpr int kSchemaVersion = 5;
// Read-only opening accepts stores from this version on (later ones only added sample and
// summary columns, which the `curves` and `summaries` views then show as NULL); older ones must
// be migrated by `campaign run`.
inline constexpr int kOldestReadableSchemaVersion = 3;
inline constexpr std::int32_t kApplicationId = 0x53494e54;  // "SINT"

// Filesystem magic numbers (statfs f_type) on which SQLite's WAL is unsafe; returns the name
// ("nfs", "lustre", ...) or empty for a local filesystem.
std::string network_filesystem_name(long f_type);

// Who owns a running task: pid + process start time (pid reuse) + boot id (reboots) + host.
struct Owner {
  int pid = 0;
  long long start_ticks = 0;
  std::string boot_id, host;
};
Owner current_owner();
bool owner_alive(const Owner& o);

enum class TaskKind { packing, run };

struct ClaimedTask {
  std::string id;
  TaskKind kind = TaskKind::run;
  std::string params;      // canonical JSON
  std::string packing_id;  // runs only
  int attempt = 0;         // 1-based number of this attempt
};

// What became of one child process.
struct AttemptOutcome {
  std::string status;         // "done", "failed", "queued" (retry), "interrupted"
  std::string failure_class;  // empty when done
  std::string failure_message;
  std::string stderr_tail;
  std::optional<int> exit_code, term_signal;
  std::optional<long> resumed_from_step;
  double wall_s = 0, user_s = 0, sys_s = 0;
  long peak_rss_kb = 0;
  int child_pid = 0;
};

// Provenance recorded with every finished run (wall/user/sys/peak memory are summed/maxed over
// attempts from the `attempt` table).
struct ProvenanceInfo {
  std::string engine_version, model_version, git_describe, source_dir, compiler, build_flags;
  std::string host, kernel, cpu_model, sqlite_version;
  int cpu_count = 0, jobs = 0, threads_per_run = 0;
  std::optional<std::int64_t> seed;
  std::string study, study_sha256;
  std::string shard, slurm_job_id, slurm_array_task_id;  // of a shard engine; empty otherwise
};

struct StatusCounts {
  long total = 0, done = 0, running = 0, failed = 0, queued = 0, interrupted = 0;
};

// Domain operations on the store; all writes are single BEGIN IMMEDIATE transactions.
class Store {
 public:
  explicit Store(Db db) : db_(std::move(db)) {}
  Db& db() { return db_; }

  // Records the study, its runs (shared by id with other studies) and packings; rebuilds the
  // `runs` view so that it has one column per axis of every registered study.
  void register_study(const Study& s);

  // Marks tasks whose owner engine is dead as interrupted. Returns how many.
  int take_over_dead(const Owner& me);

  // Expected wall seconds of each unfinished task of `study` (a run: its particle count times the
  // median seconds per particle of finished runs of the same size distribution and Z0 in this
  // store, else of the same distribution, else a built-in rate; a packing likewise).
  struct Expected {
    std::string id, packing_id, status, packing_status;  // packing_status: runs only
    TaskKind kind = TaskKind::run;
    double seconds = 0;
    double running_s = 0;  // how long it has been running (running tasks)
  };
  // (Plain SELECTs, no transaction of their own: callable inside a read or write.)
  std::vector<Expected> expected_costs(const std::string& study);
  // Seconds until the study's unfinished tasks are done on `slots` job slots: the expected costs,
  // scaled by how the finished tasks of this study compared with theirs. Empty while nothing is
  // left or nothing is known.
  std::optional<double> eta_s(const std::string& study, int slots);
  // The density a running run last reported (its heartbeat), if any.
  std::optional<double> progress_density(const std::string& run_id);

  // (Plain SELECTs too, for the engine's status line and `campaign status` / `verify`.)
  struct PackingCounts {
    long total = 0, done = 0;
  };
  PackingCounts packing_counts(const std::string& study);  // the packings of the study's runs
  int failures(const std::string& task_id);  // failed attempts counted so far (0: no such task)
  long done_runs();                          // of every study
  struct StudyEntry {
    std::string name, path;
  };
  std::vector<StudyEntry> studies();  // in registration order
  struct RunState {
    std::string run_id, axes, status;
    std::int64_t attempts = 0;
    double progress_t_s = 0, progress_density = 0, progress_mean_z = 0;  // NaN: none yet
    double heartbeat_age_s = 0;                                          // NaN: none yet
    std::string failure_class, failure_message;
  };
  // The study's runs that are running, failed or interrupted, by status, then study order.
  std::vector<RunState> unfinished_runs(const std::string& study);
  // Requeues the failed tasks (their failures reset) of `study` (its runs and their packings),
  // or of the whole store when `study` is empty. One write transaction.
  void requeue_failed(const std::string& study = {});

  // Claims the next task of `study` for `me`, longest expected first: a packing counts with the
  // longest of its unfinished runs (they wait on it), a run is claimable once its packing is
  // done; equal keys go in study order. Atomic (UPDATE ... WHERE status IN (...) under BEGIN IMMEDIATE),
  // so two engines never run the same task. Empty when nothing is claimable now.
  std::optional<ClaimedTask> claim_next(const std::string& study, const Owner& me);

  void set_child(const std::string& task_id, int child_pid, const Owner& me);
  // Heartbeat for every task `me` owns, with the latest progress of runs.
  struct Progress {
    std::string task_id;
    std::optional<double> t_s, density, mean_z;
  };
  void heartbeat(const Owner& me, const std::vector<Progress>& progress);

  // Closes an attempt. For a finished run, `samples` and `summary` go in with status done (or
  // failed for a solver-reported failure) in ONE transaction, with provenance. Returns false,
  // recording nothing, when `me` no longer owns the task (taken over meanwhile): the caller
  // must then leave the run's files to the new owner.
  [[nodiscard]] bool finish_attempt(const ClaimedTask& t, const Owner& me, const AttemptOutcome& o,
                      const std::vector<Sample>* samples, const Summary* summary,
                      const ProvenanceInfo* prov, const std::string& artifact = {});

  // The packing file of a claimed run is gone (work dir cleaned): regenerate it, then the run.
  void release_for_missing_packing(const ClaimedTask& run, const Owner& me);
  // Fails the queued runs that need a packing which failed for good.
  int fail_runs_of_packing(const std::string& packing_id, const std::string& message);

  StatusCounts counts(const std::string& study);  // runs only
  // Runs of the study still owned by a live other engine or waiting on its packings.
  long foreign_running(const std::string& study, const Owner& me);
  std::optional<std::string> packing_artifact(const std::string& packing_id);

  // Forgets `study` (when not empty: its registration and membership), then deletes the tasks no
  // study needs any more: runs that belong to no study and are not done (a done run is a result
  // and is kept), and packings that are not done and needed by no remaining run. Refuses (the db
  // untouched) when `study` is unknown or a task is running. Returns the deleted task ids.
  struct Pruned {
    std::vector<std::string> runs, packings;
    long done_runs_kept = 0;  // done runs that belong to no study
  };
  Pruned prune(const std::string& study);
  void rebuild_runs_view();

  // PRAGMA integrity_check plus: every done run has samples and a summary. Returns problems.
  std::vector<std::string> verify();

  // Marks every running task interrupted: a shard engine that restored its shard owns them all
  // (whatever ran them is gone, perhaps on another node, where owner_alive cannot tell).
  int interrupt_running(const std::string& why);

  // A consistent copy at `dest`: VACUUM INTO a temporary file beside it, switched to rollback
  // journal mode (readable on a network filesystem), fsynced, renamed over `dest`. A reader sees
  // the old copy or the new one, never a half-written file.
  void publish_to(const std::string& dest);

  // PRAGMA quick_check; empty when ok.
  std::vector<std::string> quick_check();

  // Merges the shard database `shard_path` (validated by the caller) into this one in ONE
  // transaction, keyed by run id: a run missing here is copied; one that arrives done replaces
  // one that is not; of two unfinished copies the later (more attempts, later heartbeat) wins;
  // a done run that arrives with a different result (curve or summary) is a conflict, kept
  // aside in merge_conflict, and the one here stays. No clock is read: merging the same shard
  // again changes nothing.
  struct MergeReport {
    long runs_added = 0, runs_replaced = 0, runs_unchanged = 0, runs_kept = 0, conflicts = 0;
    long packings_added = 0, packings_replaced = 0;
    std::vector<std::string> notes;  // study files that differ between shards
    std::vector<std::string> conflict_runs;
  };
  // `db_dir`: the directory the merged db will live in (packing paths are made relative to it).
  MergeReport merge_shard(const std::string& shard_path, const std::string& db_dir);

  // SHA-256 over every table's rows in a canonical order: equal for equal content.
  std::string content_sha256();

  std::optional<std::string> meta(const std::string& key);
  void set_meta(const std::string& key, const std::string& value);

 private:
  Db db_;
};

std::string status_text(const StatusCounts& c);
std::string fmt_duration(double seconds);  // 42s, 3m05s, 1h12m
// Expected wall seconds per particle of a task when no finished task is like it.
double builtin_seconds_per_particle(bool packing, const std::string& distribution);

// Copies the database `from` (any journal mode, read only) into a new file `to` with SQLite's
// backup API.
void copy_database(const std::string& from, const std::string& to);

}  // namespace sinter::campaign
