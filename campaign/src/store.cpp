// SQLite store: connection, schema and migrations, and the domain operations of the engine.
#include "sinter/campaign/store.hpp"

#include <fcntl.h>
#include <sys/statfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <map>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "sinter/campaign/study.hpp"
#include "sinter/sample_fields.hpp"
#include "sinter/text.hpp"

namespace fs = std::filesystem;

namespace sinter::campaign {

namespace {

[[noreturn]] void sql_fail(sqlite3* db, int rc, const std::string& where) {
  const char* msg = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  throw std::runtime_error(fmt::format("{}: SQLite error {}: {}", where, rc, msg));
}

// Identifier quoting for view columns built from axis names.
std::string quote_ident(const std::string& s) {
  std::string r = "\"";
  for (char c : s) {
    if (c == '"') r += '"';
    r += c;
  }
  return r + "\"";
}

std::string json_path_of(const std::string& key) { return "$." + backslash_quoted(key); }

constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ','now')";

// Schema migrations: migration k brings user_version from k-1 to k. Applied in one transaction.
const std::vector<std::string>& migrations() {
  static const std::vector<std::string> m = {
      // 1: initial schema. Tables are private; users read the views (docs/store.md).
      R"sql(
CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE study(
  name TEXT PRIMARY KEY, path TEXT NOT NULL, file_sha256 TEXT NOT NULL, document TEXT NOT NULL,
  axis_names TEXT NOT NULL, registered_at TEXT NOT NULL, updated_at TEXT NOT NULL);
CREATE TABLE task(
  id TEXT PRIMARY KEY,
  kind TEXT NOT NULL CHECK (kind IN ('packing','run')),
  packing_id TEXT,
  params TEXT NOT NULL,
  status TEXT NOT NULL DEFAULT 'queued'
    CHECK (status IN ('queued','running','done','failed','interrupted')),
  attempts INTEGER NOT NULL DEFAULT 0,
  failures INTEGER NOT NULL DEFAULT 0,
  failure_class TEXT, failure_message TEXT, stderr_tail TEXT, exit_code INTEGER, term_signal INTEGER,
  owner_pid INTEGER, owner_start_ticks INTEGER, owner_boot_id TEXT, owner_host TEXT,
  child_pid INTEGER, heartbeat_at TEXT,
  progress_t_s REAL, progress_density REAL, progress_mean_z REAL,
  created_at TEXT NOT NULL, started_at TEXT, finished_at TEXT,
  wall_s REAL NOT NULL DEFAULT 0,
  artifact TEXT);
CREATE INDEX task_by_status ON task(kind, status);
CREATE INDEX task_by_packing ON task(packing_id);
CREATE TABLE member(
  study TEXT NOT NULL, run_id TEXT NOT NULL, ordinal INTEGER NOT NULL, axes TEXT NOT NULL,
  PRIMARY KEY (study, run_id));
CREATE TABLE axis_value(
  study TEXT NOT NULL, run_id TEXT NOT NULL, name TEXT NOT NULL, value,
  PRIMARY KEY (study, run_id, name));
CREATE TABLE attempt(
  task_id TEXT NOT NULL, attempt INTEGER NOT NULL, engine_pid INTEGER, child_pid INTEGER,
  started_at TEXT NOT NULL, ended_at TEXT, outcome TEXT, failure_class TEXT, failure_message TEXT,
  exit_code INTEGER, term_signal INTEGER, stderr_tail TEXT, resumed_from_step INTEGER,
  wall_s REAL, user_s REAL, sys_s REAL, peak_rss_kb INTEGER,
  PRIMARY KEY (task_id, attempt));
CREATE TABLE sample(
  run_id TEXT NOT NULL, seq INTEGER NOT NULL, step INTEGER, t_s REAL, temperature_K REAL,
  density REAL, mean_z REAL, box_m REAL, strain_rate_1_s REAL, neck_ratio_mean REAL,
  neck_ratio_sd REAL, contacts INTEGER, contacts_formed INTEGER, contacts_lost INTEGER,
  solver_iterations INTEGER, solver_residual REAL, inertia_ratio REAL,
  out_of_range_fraction REAL, wall_s REAL, z_histogram TEXT,
  PRIMARY KEY (run_id, seq)) WITHOUT ROWID;
CREATE TABLE run_summary(
  run_id TEXT PRIMARY KEY, time_to_070_s REAL, time_to_075_s REAL, time_to_080_s REAL,
  time_to_085_s REAL, final_density REAL, final_mean_z REAL, final_time_s REAL, steps INTEGER,
  failure_class TEXT, failure_message TEXT, stop_reason TEXT, out_of_range_fraction REAL,
  law_evaluations INTEGER, cg_iterations_total INTEGER, neighbor_rebuilds INTEGER);
CREATE TABLE run_provenance(
  task_id TEXT PRIMARY KEY, engine_version TEXT, model_version TEXT, git_describe TEXT,
  source_dir TEXT, compiler TEXT, build_flags TEXT, host TEXT, kernel TEXT, cpu_model TEXT,
  cpu_count INTEGER, jobs INTEGER, threads_per_run INTEGER, seed INTEGER, study TEXT,
  study_sha256 TEXT, attempts INTEGER, wall_s REAL, user_s REAL, sys_s REAL,
  peak_rss_kb INTEGER, sqlite_version TEXT, recorded_at TEXT NOT NULL);

CREATE VIEW curves AS
  SELECT run_id, seq, step, t_s, temperature_K, density, mean_z, box_m, strain_rate_1_s,
         neck_ratio_mean, neck_ratio_sd, contacts, contacts_formed, contacts_lost,
         solver_iterations, solver_residual, inertia_ratio, out_of_range_fraction, wall_s,
         z_histogram
  FROM sample;
CREATE VIEW summaries AS
  SELECT s.run_id, t.status, s.time_to_070_s, s.time_to_075_s, s.time_to_080_s, s.time_to_085_s,
         s.final_density, s.final_mean_z, s.final_time_s, s.steps, s.failure_class,
         s.failure_message, s.stop_reason, s.out_of_range_fraction, s.law_evaluations,
         s.cg_iterations_total, s.neighbor_rebuilds
  FROM run_summary s JOIN task t ON t.id = s.run_id;
CREATE VIEW provenance AS
  SELECT task_id AS run_id, engine_version, model_version, git_describe, source_dir, compiler,
         build_flags, host, kernel, cpu_model, cpu_count, jobs, threads_per_run, seed, study,
         study_sha256, attempts, wall_s, user_s, sys_s, peak_rss_kb, sqlite_version, recorded_at
  FROM run_provenance;
CREATE VIEW packings AS
  SELECT id AS packing_id, status, attempts, failure_class, failure_message, artifact AS path,
         json_extract(params, '$.seed') AS seed, json_extract(params, '$.n_particles') AS n_particles,
         created_at, started_at, finished_at, wall_s, params
  FROM task WHERE kind = 'packing';
CREATE VIEW attempts AS
  SELECT task_id AS id, attempt, outcome, failure_class, failure_message, exit_code, term_signal,
         resumed_from_step, started_at, ended_at, wall_s, user_s, sys_s, peak_rss_kb, engine_pid,
         child_pid, stderr_tail
  FROM attempt;
CREATE VIEW axes AS SELECT study, run_id, name, value FROM axis_value;
CREATE VIEW studies AS
  SELECT name AS study, path, file_sha256, registered_at, updated_at, axis_names,
         (SELECT count(*) FROM member m WHERE m.study = study.name) AS runs
  FROM study;
)sql",
      // 2: the solver's counters of issue 11 (solves, rejected steps, factorisations).
      R"sql(
ALTER TABLE run_summary ADD COLUMN solves INTEGER;
ALTER TABLE run_summary ADD COLUMN rejected_steps INTEGER;
ALTER TABLE run_summary ADD COLUMN factorizations INTEGER;
DROP VIEW summaries;
CREATE VIEW summaries AS
  SELECT s.run_id, t.status, s.time_to_070_s, s.time_to_075_s, s.time_to_080_s, s.time_to_085_s,
         s.final_density, s.final_mean_z, s.final_time_s, s.steps, s.failure_class,
         s.failure_message, s.stop_reason, s.out_of_range_fraction, s.law_evaluations,
         s.cg_iterations_total, s.neighbor_rebuilds, s.solves, s.rejected_steps, s.factorizations
  FROM run_summary s JOIN task t ON t.id = s.run_id;
)sql",
      // 3: shards and merges (issue 13): which shard and SLURM task produced a run, and the
      // results a merge kept aside because another copy of the run differs.
      R"sql(
ALTER TABLE run_provenance ADD COLUMN shard TEXT;
ALTER TABLE run_provenance ADD COLUMN slurm_job_id TEXT;
ALTER TABLE run_provenance ADD COLUMN slurm_array_task_id TEXT;
DROP VIEW provenance;
CREATE VIEW provenance AS
  SELECT task_id AS run_id, engine_version, model_version, git_describe, source_dir, compiler,
         build_flags, host, kernel, cpu_model, cpu_count, jobs, threads_per_run, seed, study,
         study_sha256, attempts, wall_s, user_s, sys_s, peak_rss_kb, sqlite_version, recorded_at,
         shard, slurm_job_id, slurm_array_task_id
  FROM run_provenance;
CREATE TABLE merge_conflict(
  run_id TEXT NOT NULL, shard_db TEXT NOT NULL, shard TEXT, kept_sha256 TEXT NOT NULL,
  incoming_sha256 TEXT NOT NULL, incoming_summary TEXT NOT NULL, incoming_provenance TEXT,
  PRIMARY KEY (run_id, incoming_sha256));
CREATE VIEW merge_conflicts AS
  SELECT run_id, shard_db, shard, kept_sha256, incoming_sha256, incoming_summary,
         incoming_provenance FROM merge_conflict;
)sql",
      // 4: the background drag of each sample (it was in the CSV only). The `curves` view is
      // rebuilt from the field list after the migrations (curves_view_sql).
      R"sql(
ALTER TABLE sample ADD COLUMN background_drag_N_s_m REAL;
)sql",
      // 5: the out-of-range evaluations by class (issue 17; docs/store.md).
      R"sql(
ALTER TABLE run_summary ADD COLUMN oor_held INTEGER;
ALTER TABLE run_summary ADD COLUMN oor_no_lattice INTEGER;
ALTER TABLE run_summary ADD COLUMN oor_below_sc INTEGER;
ALTER TABLE run_summary ADD COLUMN oor_below_bcc INTEGER;
ALTER TABLE run_summary ADD COLUMN oor_above INTEGER;
ALTER TABLE run_summary ADD COLUMN oor_other INTEGER;
DROP VIEW summaries;
CREATE VIEW summaries AS
  SELECT s.run_id, t.status, s.time_to_070_s, s.time_to_075_s, s.time_to_080_s, s.time_to_085_s,
         s.final_density, s.final_mean_z, s.final_time_s, s.steps, s.failure_class,
         s.failure_message, s.stop_reason, s.out_of_range_fraction, s.law_evaluations,
         s.cg_iterations_total, s.neighbor_rebuilds, s.solves, s.rejected_steps, s.factorizations,
         s.oor_held, s.oor_no_lattice, s.oor_below_sc, s.oor_below_bcc, s.oor_above, s.oor_other
  FROM run_summary s JOIN task t ON t.id = s.run_id;
)sql",
  };
  return m;
}

// The `curves` view: run_id, seq and every field of Sample (sinter/sample_fields.hpp) that the
// sample table has; a field without a column (a store older than the field, opened read-only)
// shows as NULL. `temp`: a TEMP view, which shadows the stored one of the same name.
std::string curves_view_sql(const std::set<std::string>& sample_columns, bool temp) {
  std::string cols = "run_id, seq";
  for_each_sample_field([&](const auto& field) {
    cols += std::string(sample_columns.count(field.name) ? ", " : ", NULL AS ") + field.name;
  });
  return fmt::format("DROP VIEW IF EXISTS {}curves; CREATE {}VIEW curves AS SELECT {} FROM sample;",
                     temp ? "temp." : "main.", temp ? "TEMP " : "", cols);
}

// The `runs` view: fixed columns plus one per axis (union over studies; NULL where a study
// lacks the axis). Rebuilt whenever a study is registered.
std::string runs_view_sql(const std::vector<std::string>& axis_names) {
  static const std::set<std::string> fixed = {
      "study", "run_id", "ordinal", "packing_id", "status", "attempts", "failures",
      "failure_class", "failure_message", "created_at", "started_at", "finished_at", "wall_s",
      "heartbeat_at", "progress_t_s", "progress_density", "progress_mean_z", "axes", "params"};
  std::string cols;
  for (const auto& a : axis_names) {
    std::string col = fixed.count(a) ? "axis_" + a : a;
    cols += fmt::format("  json_extract(m.axes, '{}') AS {},\n", json_path_of(a), quote_ident(col));
  }
  return fmt::format(R"sql(
CREATE VIEW runs AS SELECT
  m.study, t.id AS run_id, m.ordinal,
{}  t.packing_id, t.status, t.attempts, t.failures, t.failure_class, t.failure_message,
  t.created_at, t.started_at, t.finished_at, t.wall_s, t.heartbeat_at,
  t.progress_t_s, t.progress_density, t.progress_mean_z, m.axes, t.params
FROM member m JOIN task t ON t.id = m.run_id;)sql",
                     cols);
}

bool file_is_wal(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  unsigned char h[20] = {};
  if (!f.read(reinterpret_cast<char*>(h), 20)) return false;
  return h[18] == 2 && h[19] == 2;
}

void busy_retry(const std::function<int()>& f, sqlite3* db, const std::string& where) {
  // Changing the journal mode of a fresh file can report BUSY without calling the busy handler
  // when several processes open it at once; retry for a while.
  for (int i = 0;; ++i) {
    int rc = f();
    if (rc == SQLITE_OK || rc == SQLITE_DONE || rc == SQLITE_ROW) return;
    if ((rc != SQLITE_BUSY && rc != SQLITE_LOCKED) || i > 400) sql_fail(db, rc, where);
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
}

std::int64_t pragma_int(Db& db, const std::string& name) {
  auto st = db.prepare("PRAGMA " + name);
  st.step();
  return st.int64(0);
}

std::set<std::string> sample_columns(Db& db) {
  std::set<std::string> cols;
  auto st = db.prepare("SELECT name FROM pragma_table_info('sample')");
  while (st.step()) cols.insert(st.text(0));
  return cols;
}

}  // namespace

// ---------------------------------------------------------------- Statement

Statement::Statement(sqlite3* db, const std::string& sql, const std::string& where)
    : db_(db), where_(where) {
  int rc = sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr);
  if (rc != SQLITE_OK) sql_fail(db, rc, where + ": preparing `" + sql.substr(0, 80) + "`");
}
Statement::~Statement() { sqlite3_finalize(stmt_); }
Statement::Statement(Statement&& o) noexcept : db_(o.db_), stmt_(o.stmt_), where_(o.where_) {
  o.stmt_ = nullptr;
}
Statement& Statement::bind(int i, std::int64_t v) {
  sqlite3_bind_int64(stmt_, i, v);
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (std::isfinite(v))
    sqlite3_bind_double(stmt_, i, v);
  else
    sqlite3_bind_null(stmt_, i);
  return *this;
}
Statement& Statement::bind(int i, const std::string& v) {
  sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  return *this;
}
Statement& Statement::bind_null(int i) {
  sqlite3_bind_null(stmt_, i);
  return *this;
}
bool Statement::step() {
  int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  std::string msg = sqlite3_errmsg(db_);
  sqlite3_reset(stmt_);
  throw std::runtime_error(fmt::format("{}: SQLite error {}: {}", where_, rc, msg));
}
void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}
int Statement::columns() const { return sqlite3_column_count(stmt_); }
std::string Statement::column_name(int c) const { return sqlite3_column_name(stmt_, c); }
bool Statement::is_null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
int Statement::type(int c) const { return sqlite3_column_type(stmt_, c); }
std::int64_t Statement::int64(int c) const { return sqlite3_column_int64(stmt_, c); }
double Statement::real(int c) const {
  return is_null(c) ? std::nan("") : sqlite3_column_double(stmt_, c);
}
std::string Statement::text(int c) const {
  auto p = sqlite3_column_text(stmt_, c);
  return p ? std::string(reinterpret_cast<const char*>(p),
                         static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c)))
           : std::string();
}

// ---------------------------------------------------------------- Db

Db::~Db() {
  if (db_) sqlite3_close_v2(db_);
}
Db::Db(Db&& o) noexcept : db_(o.db_), path_(std::move(o.path_)) { o.db_ = nullptr; }
Db& Db::operator=(Db&& o) noexcept {
  if (this != &o) {
    if (db_) sqlite3_close_v2(db_);
    db_ = o.db_;
    path_ = std::move(o.path_);
    o.db_ = nullptr;
  }
  return *this;
}

void Db::exec(const std::string& sql) {
  char* err = nullptr;
  int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  if (rc != SQLITE_OK) {
    std::string msg = err ? err : sqlite3_errstr(rc);
    sqlite3_free(err);
    throw std::runtime_error(fmt::format("{}: SQLite error {}: {}", path_, rc, msg));
  }
}
Statement Db::prepare(const std::string& sql) { return Statement(db_, sql, path_); }
std::int64_t Db::changes() const { return sqlite3_changes64(db_); }
void Db::begin_immediate() { exec("BEGIN IMMEDIATE"); }
void Db::commit() { exec("COMMIT"); }
void Db::rollback() {
  if (db_ && !sqlite3_get_autocommit(db_)) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
}

std::string network_filesystem_name(long f_type) {
  static const std::map<unsigned long, const char*> names = {
      {0x6969UL, "nfs"},         {0x517BUL, "smb"},          {0xFF534D42UL, "cifs"},
      {0xFE534D42UL, "smb2"},    {0x0BD00BD0UL, "lustre"},   {0x47504653UL, "gpfs"},
      {0x00C36400UL, "ceph"},    {0x5346414FUL, "afs"},      {0x01021997UL, "9p"},
      {0x65735546UL, "fuse"},    {0x19830326UL, "beegfs"},   {0xAAD7AAEAUL, "panfs"},
      {0x7461636FUL, "ocfs2"},   {0x01161970UL, "gfs2"}};
  auto it = names.find(static_cast<unsigned long>(f_type) & 0xFFFFFFFFUL);
  return it == names.end() ? std::string() : it->second;
}

Db Db::open(const std::string& path, OpenMode mode) {
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  if (mode == OpenMode::read_only && !exists)
    throw InputError(fmt::format("{}: no such database file", path));
  if (exists && fs::is_directory(path, ec))
    throw InputError(fmt::format("{}: is a directory, expected an SQLite database file", path));
  fs::path dir = fs::absolute(path).parent_path();
  if (!fs::is_directory(dir, ec))
    throw InputError(fmt::format("{}: {} {}", path, dir.string(),
                                 fs::exists(dir, ec) ? "is not a directory" : "does not exist"));

  struct statfs sfs{};
  if (statfs(dir.c_str(), &sfs) == 0) {
    std::string netfs = network_filesystem_name(static_cast<long>(sfs.f_type));
    const char* allow = std::getenv("SINTER_ALLOW_NETWORK_FS");
    bool refuse = !netfs.empty() && !(allow && std::string(allow) == "1");
    if (refuse && mode == OpenMode::read_only && !file_is_wal(path)) refuse = false;
    if (refuse)
      throw InputError(fmt::format(
          "{}: the directory is on a network filesystem ({}); SQLite's WAL mode needs shared "
          "memory on a local disk and can corrupt the database there. Put the database on a "
          "local disk (e.g. node-local /tmp or $TMPDIR) and copy it afterwards with "
          "`sqlite3 DB \"VACUUM INTO 'copy.db'\"` (set SINTER_ALLOW_NETWORK_FS=1 to override)",
          path, netfs));
  }
  if (mode == OpenMode::read_write) {
    // Check writability ourselves so the message names the file instead of "readonly db".
    if (exists ? access(path.c_str(), W_OK) != 0 : access(dir.c_str(), W_OK) != 0)
      throw InputError(fmt::format("{}: not writable ({})", exists ? path : dir.string(),
                                   std::strerror(errno)));
  }

  Db db;
  db.path_ = path;
  int flags = mode == OpenMode::read_only ? SQLITE_OPEN_READONLY
                                          : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE;
  int rc = sqlite3_open_v2(path.c_str(), &db.db_, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK)
    throw InputError(fmt::format("{}: cannot open database: {}", path,
                                 db.db_ ? sqlite3_errmsg(db.db_) : sqlite3_errstr(rc)));
  sqlite3_busy_timeout(db.db_, 30000);
  sqlite3_extended_result_codes(db.db_, 0);

  // A read first: a non-SQLite or corrupt file fails here, before anything is written.
  std::int64_t version = 0, app_id = 0, objects = 0;
  try {
    // One snapshot: another process may be creating the schema right now.
    db.read([&] {
      version = pragma_int(db, "user_version");
      app_id = pragma_int(db, "application_id");
      auto st = db.prepare("SELECT count(*) FROM sqlite_schema");
      st.step();
      objects = st.int64(0);
    });
  } catch (const std::exception& e) {
    std::string why = e.what();  // SQLite's own message; it may start with the path already
    if (why.rfind(path + ": ", 0) == 0) why.erase(0, path.size() + 2);
    throw InputError(fmt::format("{}: not a readable SQLite database ({})", path, why));
  }
  if ((version > 0 || objects > 0) && app_id != kApplicationId)
    throw InputError(fmt::format(
        "{}: an SQLite database, but not a sinter campaign store (application_id {:#x})", path,
        app_id));
  if (version > kSchemaVersion)
    throw InputError(fmt::format("{}: schema version {} is newer than this sinter ({}); use a "
                                 "newer sinter", path, version, kSchemaVersion));

  if (mode == OpenMode::read_only) {
    if (version == 0)
      throw InputError(fmt::format("{}: an empty database, not a sinter campaign store", path));
    if (version < kOldestReadableSchemaVersion)
      throw InputError(fmt::format("{}: schema version {} is older than this sinter's ({}); "
                                   "run `sinter campaign run` on it once to migrate",
                                   path, version, kSchemaVersion));
    // Since version 3 the migrations only add columns: show them as NULL, read-only.
    if (version < kSchemaVersion) db.exec(curves_view_sql(sample_columns(db), true));
    if (version < 5)  // before the summaries' oor_* columns
      db.exec("CREATE TEMP VIEW summaries AS SELECT *, NULL AS oor_held, NULL AS oor_no_lattice, NULL AS oor_below_sc, "
              "NULL AS oor_below_bcc, NULL AS oor_above, NULL AS oor_other FROM main.summaries;");
    db.exec("PRAGMA query_only=1");
    return db;
  }

  busy_retry(
      [&] { return sqlite3_exec(db.db_, "PRAGMA journal_mode=WAL", nullptr, nullptr, nullptr); },
      db.db_, path + ": enabling WAL");
  {
    auto st = db.prepare("PRAGMA journal_mode");
    st.step();
    if (st.text(0) != "wal")
      throw InputError(fmt::format("{}: could not enable WAL mode (journal_mode is {})", path,
                                   st.text(0)));
  }
  db.exec("PRAGMA synchronous=NORMAL");  // WAL + NORMAL: durable at checkpoints, never corrupt
  db.exec("PRAGMA foreign_keys=ON");
  if (version < kSchemaVersion) {
    // Migrations in one IMMEDIATE transaction; the version is re-read under the lock so that
    // several processes opening a fresh file at once apply them exactly once.
    db.write([&] {
      std::int64_t v = pragma_int(db, "user_version");
      for (std::size_t k = static_cast<std::size_t>(v); k < migrations().size(); ++k)
        db.exec(migrations()[k]);
      if (v < kSchemaVersion) {
        db.exec(curves_view_sql(sample_columns(db), false));
        db.exec(fmt::format("PRAGMA application_id={}", kApplicationId));
        db.exec(fmt::format("PRAGMA user_version={}", kSchemaVersion));
      }
      if (v == 0) db.exec(runs_view_sql({}));
    });
  }
  return db;
}

// ---------------------------------------------------------------- Store

std::optional<std::string> Store::meta(const std::string& key) {
  auto st = db_.prepare("SELECT value FROM meta WHERE key = ?");
  st.bind(1, key);
  if (st.step()) return st.text(0);
  return std::nullopt;
}
void Store::set_meta(const std::string& key, const std::string& value) {
  db_.write([&] {
    db_.prepare("INSERT INTO meta(key, value) VALUES (?, ?) "
                "ON CONFLICT(key) DO UPDATE SET value = excluded.value")
        .bind(1, key)
        .bind(2, value)
        .run();
  });
}

void Store::register_study(const Study& s) {
  db_.write([&] {
    auto up = db_.prepare(fmt::format(
        "INSERT INTO study(name, path, file_sha256, document, axis_names, registered_at, "
        "updated_at) VALUES (?1, ?2, ?3, ?4, ?5, {0}, {0}) ON CONFLICT(name) DO UPDATE SET "
        "path = ?2, file_sha256 = ?3, document = ?4, axis_names = ?5, updated_at = {0} "
        "WHERE file_sha256 <> ?3 OR path <> ?2",
        kNow));
    up.bind(1, s.name)
        .bind(2, s.path)
        .bind(3, s.file_sha256)
        .bind(4, s.document.dump())
        .bind(5, nlohmann::json(s.axis_names).dump())
        .run();
    auto task = db_.prepare(fmt::format(
        "INSERT INTO task(id, kind, packing_id, params, created_at) VALUES (?, ?, ?, ?, {}) "
        "ON CONFLICT(id) DO NOTHING",
        kNow));
    for (const auto& p : s.packings)
      task.bind(1, p.id).bind(2, "packing").bind_null(3).bind(4, canonical_json(p.params)).run();
    for (const auto& r : s.runs)
      task.bind(1, r.id).bind(2, "run").bind(3, r.packing.id).bind(4, canonical_json(r.params)).run();
    // Membership is replaced: an edited study keeps the tasks (and results) it still uses.
    db_.prepare("DELETE FROM member WHERE study = ?").bind(1, s.name).run();
    db_.prepare("DELETE FROM axis_value WHERE study = ?").bind(1, s.name).run();
    auto mem = db_.prepare("INSERT OR REPLACE INTO member(study, run_id, ordinal, axes) VALUES (?, ?, ?, ?)");
    auto ax = db_.prepare("INSERT OR REPLACE INTO axis_value(study, run_id, name, value) VALUES (?, ?, ?, ?)");
    for (const auto& r : s.runs) {
      mem.bind(1, s.name).bind(2, r.id).bind(3, r.ordinal).bind(4, r.axes.dump()).run();
      for (auto it = r.axes.begin(); it != r.axes.end(); ++it) {
        ax.bind(1, s.name).bind(2, r.id).bind(3, it.key());
        const auto& v = it.value();
        if (v.is_number_integer())
          ax.bind(4, v.get<std::int64_t>());
        else if (v.is_number())
          ax.bind(4, v.get<double>());
        else if (v.is_string())
          ax.bind(4, v.get<std::string>());
        else if (v.is_boolean())
          ax.bind(4, v.get<bool>() ? 1 : 0);
        else
          ax.bind(4, v.dump());
        ax.run();
      }
    }
    rebuild_runs_view();
  });
}

void Store::rebuild_runs_view() {
  // Union of the axes of all studies, in first-seen order.
  std::vector<std::string> names;
  std::set<std::string> seen;
  auto st = db_.prepare("SELECT axis_names FROM study ORDER BY registered_at, name");
  while (st.step())
    for (const auto& a : nlohmann::json::parse(st.text(0)))
      if (seen.insert(a.get<std::string>()).second) names.push_back(a.get<std::string>());
  db_.exec("DROP VIEW IF EXISTS runs");
  db_.exec(runs_view_sql(names));
}

Store::Pruned Store::prune(const std::string& study) {
  return db_.write([&] {
    auto running = db_.prepare("SELECT id FROM task WHERE status = 'running' LIMIT 1");
    if (running.step())
      throw InputError(db_.path() + ": task " + running.text(0).substr(0, 12) +
                       " is running: stop its campaign first (a campaign that died is taken over "
                       "by the next `sinter campaign run`)");
    running.reset();
    if (!study.empty()) {
      auto known = db_.prepare("SELECT count(*) FROM study WHERE name = ?");
      known.bind(1, study).step();
      if (known.int64(0) == 0) {
        std::string names;
        auto all = db_.prepare("SELECT name FROM study ORDER BY name");
        while (all.step()) names += (names.empty() ? "" : ", ") + all.text(0);
        throw InputError(db_.path() + ": no study named '" + study + "' (studies: " +
                         (names.empty() ? "none" : names) + ")");
      }
      known.reset();
      db_.prepare("DELETE FROM member WHERE study = ?").bind(1, study).run();
      db_.prepare("DELETE FROM axis_value WHERE study = ?").bind(1, study).run();
      db_.prepare("DELETE FROM study WHERE name = ?").bind(1, study).run();
    }
    Pruned out;
    auto ids = [&](const std::string& sql) {
      std::vector<std::string> v;
      auto st = db_.prepare(sql);
      while (st.step()) v.push_back(st.text(0));
      return v;
    };
    out.runs = ids("SELECT id FROM task WHERE kind = 'run' AND status <> 'done' AND "
                   "id NOT IN (SELECT run_id FROM member) ORDER BY id");
    auto del_task = db_.prepare("DELETE FROM task WHERE id = ?");
    auto del_att = db_.prepare("DELETE FROM attempt WHERE task_id = ?");
    for (const auto& id : out.runs) del_task.bind(1, id).run(), del_att.bind(1, id).run();
    out.packings = ids("SELECT id FROM task WHERE kind = 'packing' AND status <> 'done' AND id NOT IN "
                       "(SELECT packing_id FROM task WHERE kind = 'run') ORDER BY id");
    for (const auto& id : out.packings) del_task.bind(1, id).run(), del_att.bind(1, id).run();
    auto kept = db_.prepare("SELECT count(*) FROM task WHERE kind = 'run' AND status = 'done' AND "
                            "id NOT IN (SELECT run_id FROM member)");
    kept.step();
    out.done_runs_kept = static_cast<long>(kept.int64(0));
    kept.reset();
    rebuild_runs_view();
    return out;
  });
}

int Store::take_over_dead(const Owner& me) {
  return db_.write([&] {
    struct Stale {
      std::string id;
      int attempt;
    };
    std::vector<Stale> dead;
    auto st = db_.prepare(
        "SELECT id, attempts, owner_pid, owner_start_ticks, owner_boot_id, owner_host FROM task "
        "WHERE status = 'running'");
    while (st.step()) {
      Owner o{static_cast<int>(st.int64(2)), st.int64(3), st.text(4), st.text(5)};
      bool mine = o.pid == me.pid && o.start_ticks == me.start_ticks && o.boot_id == me.boot_id;
      if (!mine && !owner_alive(o)) dead.push_back({st.text(0), static_cast<int>(st.int64(1))});
    }
    auto upd = db_.prepare(
        "UPDATE task SET status = 'interrupted', owner_pid = NULL, owner_start_ticks = NULL, "
        "owner_boot_id = NULL, owner_host = NULL, child_pid = NULL, failure_class = 'engine_lost', "
        "failure_message = 'the engine that ran it died; taken over' WHERE id = ? AND status = 'running'");
    auto att = db_.prepare(fmt::format(
        "UPDATE attempt SET ended_at = {}, outcome = 'interrupted', failure_class = 'engine_lost' "
        "WHERE task_id = ? AND attempt = ? AND ended_at IS NULL",
        kNow));
    for (const auto& d : dead) {
      upd.bind(1, d.id).run();
      att.bind(1, d.id).bind(2, d.attempt).run();
    }
    // Runs still queued behind a packing that failed for good (an engine died in between).
    db_.exec(fmt::format(
        "UPDATE task SET status = 'failed', failure_class = 'packing_failed', failure_message = "
        "'its packing failed', finished_at = {} WHERE kind = 'run' AND status IN "
        "('queued','interrupted') AND packing_id IN (SELECT id FROM task WHERE kind = 'packing' "
        "AND status = 'failed')",
        kNow));
    return static_cast<int>(dead.size());
  });
}

double builtin_seconds_per_particle(bool packing, const std::string& distribution) {
  // This machine, one thread, the paper campaign of results/paper.db (model version 2): a
  // log-normal run takes ~5x a mono-sized one, a log-normal packing ~10x.
  const bool mono = distribution == "mono";
  return packing ? (mono ? 1e-3 : 1e-2) : (mono ? 2e-3 : 1e-2);
}

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

// "The task (of table alias `task`) is owned by this engine", with parameters ?first to
// ?first+2. The start time tells a reused pid apart, as in take_over_dead: a claim left by an
// earlier process with this pid and boot id is not ours.
std::string owned_by_me(const std::string& task, int first) {
  return fmt::format("{0}.owner_pid = ?{1} AND {0}.owner_start_ticks = ?{2} AND {0}.owner_boot_id = ?{3}",
                     task, first, first + 1, first + 2);
}
Statement& bind_owner(Statement& st, int first, const Owner& me) {
  return st.bind(first, me.pid).bind(first + 1, static_cast<std::int64_t>(me.start_ticks))
      .bind(first + 2, me.boot_id);
}
}  // namespace

std::vector<Store::Expected> Store::expected_costs(const std::string& study) {
  // Per-particle wall seconds of finished tasks, by kind|distribution|z0 and kind|distribution.
  std::map<std::string, std::vector<double>> rates;
  auto hist = db_.prepare(
      "SELECT t.kind, json_extract(p.params, '$.distribution'), json_extract(p.params, '$.target_z'), "
      "t.wall_s / json_extract(p.params, '$.n_particles') FROM task t "
      "JOIN task p ON p.id = coalesce(t.packing_id, t.id) "
      "WHERE t.status = 'done' AND t.wall_s > 0 AND json_extract(p.params, '$.n_particles') > 0");
  while (hist.step()) {
    const std::string kd = hist.text(0) + "|" + hist.text(1);
    rates[kd + "|" + fmt::format("{:g}", hist.real(2))].push_back(hist.real(3));
    rates[kd].push_back(hist.real(3));
  }
  std::map<std::string, double> rate_of;
  for (const auto& [k, v] : rates) rate_of[k] = median(v);
  auto st = db_.prepare(
      "SELECT DISTINCT t.id, t.kind, coalesce(t.packing_id, ''), t.status, "
      " json_extract(p.params, '$.distribution'), json_extract(p.params, '$.target_z'), "
      " json_extract(p.params, '$.n_particles'), "
      " CASE WHEN t.status = 'running' THEN (julianday('now') - julianday(t.started_at)) * 86400 "
      " ELSE 0 END, coalesce((SELECT status FROM task WHERE id = t.packing_id), '') "
      "FROM member m JOIN task r ON r.id = m.run_id JOIN task t ON t.id IN (r.id, r.packing_id) "
      "JOIN task p ON p.id = coalesce(t.packing_id, t.id) "
      "WHERE m.study = ?1 AND r.status IN ('queued','interrupted','running') "
      "  AND t.status IN ('queued','interrupted','running')");
  st.bind(1, study);
  std::vector<Expected> out;
  while (st.step()) {
    Expected x;
    x.id = st.text(0);
    x.kind = st.text(1) == "packing" ? TaskKind::packing : TaskKind::run;
    x.packing_id = st.text(2);
    x.status = st.text(3);
    const std::string kd = st.text(1) + "|" + st.text(4);
    const auto exact = rate_of.find(kd + "|" + fmt::format("{:g}", st.real(5)));
    const auto near = rate_of.find(kd);
    const double rate = exact != rate_of.end() ? exact->second
                        : near != rate_of.end() ? near->second
                                                : builtin_seconds_per_particle(x.kind == TaskKind::packing, st.text(4));
    x.seconds = rate * st.real(6);
    x.running_s = st.real(7);
    x.packing_status = st.text(8);
    out.push_back(std::move(x));
  }
  return out;
}

std::optional<double> Store::eta_s(const std::string& study, int slots) {
  const std::vector<Expected> left = expected_costs(study);
  if (left.empty()) return std::nullopt;
  // A running task has left what its expectation has not used up (a tenth at least).
  double work = 0;
  for (const Expected& x : left) work += std::max(x.seconds - x.running_s, 0.1 * x.seconds);
  return work / std::max(1, slots);
}

std::optional<double> Store::progress_density(const std::string& run_id) {
  auto st = db_.prepare("SELECT progress_density FROM task WHERE id = ? AND progress_density IS NOT NULL");
  st.bind(1, run_id);
  if (!st.step()) return std::nullopt;
  return st.real(0);
}

Store::PackingCounts Store::packing_counts(const std::string& study) {
  auto st = db_.prepare(
      "SELECT count(*), total(status = 'done') FROM task WHERE id IN (SELECT r.packing_id FROM "
      "member m JOIN task r ON r.id = m.run_id WHERE m.study = ?)");
  st.bind(1, study);
  PackingCounts c;
  if (st.step()) c = {static_cast<long>(st.int64(0)), static_cast<long>(st.real(1))};
  return c;
}

int Store::failures(const std::string& task_id) {
  auto st = db_.prepare("SELECT failures FROM task WHERE id = ?");
  st.bind(1, task_id);
  return st.step() ? static_cast<int>(st.int64(0)) : 0;
}

void Store::requeue_failed(const std::string& study) {
  db_.write([&] {
    if (study.empty()) {
      db_.exec("UPDATE task SET status = 'queued', failures = 0 WHERE status = 'failed'");
      return;
    }
    db_.prepare(
           "UPDATE task SET status = 'queued', failures = 0 WHERE status = 'failed' AND "
           "(id IN (SELECT run_id FROM member WHERE study = ?1) OR id IN (SELECT r.packing_id "
           "FROM member m JOIN task r ON r.id = m.run_id WHERE m.study = ?1))")
        .bind(1, study).run();
  });
}

long Store::done_runs() {
  auto st = db_.prepare("SELECT count(*) FROM task WHERE kind = 'run' AND status = 'done'");
  st.step();
  return static_cast<long>(st.int64(0));
}

std::vector<Store::StudyEntry> Store::studies() {
  std::vector<StudyEntry> out;
  auto st = db_.prepare("SELECT name, path FROM study ORDER BY registered_at, name");
  while (st.step()) out.push_back({st.text(0), st.text(1)});
  return out;
}

std::vector<Store::RunState> Store::unfinished_runs(const std::string& study) {
  std::vector<RunState> out;
  auto r = db_.prepare(
      "SELECT run_id, axes, status, attempts, progress_t_s, progress_density, "
      "progress_mean_z, (julianday('now') - julianday(heartbeat_at)) * 86400, "
      "failure_class, failure_message FROM runs WHERE study = ? AND status IN "
      "('running','failed','interrupted') ORDER BY status, ordinal");
  r.bind(1, study);
  while (r.step())
    out.push_back({r.text(0), r.text(1), r.text(2), r.int64(3), r.real(4), r.real(5), r.real(6),
                   r.real(7), r.text(8), r.text(9)});
  return out;
}

std::optional<ClaimedTask> Store::claim_next(const std::string& study, const Owner& me) {
  return db_.write([&]() -> std::optional<ClaimedTask> {
    const std::vector<Expected> left = expected_costs(study);
    std::map<std::string, double> longest_run;  // by packing: its longest unfinished run
    for (const Expected& x : left)
      if (x.kind == TaskKind::run) longest_run[x.packing_id] = std::max(longest_run[x.packing_id], x.seconds);
    auto ord = db_.prepare(
        "SELECT r.id, r.packing_id, m.ordinal FROM member m JOIN task r ON r.id = m.run_id "
        "WHERE m.study = ?1 AND r.status IN ('queued','interrupted','running')");
    ord.bind(1, study);
    std::map<std::string, long> ordinal;  // a packing takes its first run's
    while (ord.step()) {
      const long o = static_cast<long>(ord.int64(2));
      for (const std::string& id : {ord.text(0), ord.text(1)}) {
        auto [it, fresh] = ordinal.emplace(id, o);
        if (!fresh) it->second = std::min(it->second, o);
      }
    }
    std::string id;
    double best_key = -1;
    long best_ord = 0;
    for (const Expected& x : left) {
      if (x.status == "running") continue;
      double key;
      if (x.kind == TaskKind::packing) {
        key = x.seconds + longest_run[x.id];
      } else {
        if (x.packing_status != "done") continue;
        key = x.seconds;
      }
      const long o = ordinal[x.id];
      if (key > best_key || (key == best_key && o < best_ord)) id = x.id, best_key = key, best_ord = o;
    }
    if (id.empty()) return std::nullopt;
    auto claim = db_.prepare(fmt::format(
        "UPDATE task SET status = 'running', attempts = attempts + 1, owner_pid = ?2, "
        "owner_start_ticks = ?3, owner_boot_id = ?4, owner_host = ?5, child_pid = NULL, "
        "heartbeat_at = {0}, started_at = coalesce(started_at, {0}) "
        "WHERE id = ?1 AND status IN ('queued','interrupted') "
        "RETURNING kind, params, coalesce(packing_id, ''), attempts",
        kNow));
    claim.bind(1, id).bind(2, me.pid).bind(3, static_cast<std::int64_t>(me.start_ticks))
        .bind(4, me.boot_id).bind(5, me.host);
    if (!claim.step()) return std::nullopt;
    ClaimedTask t;
    t.id = id;
    t.kind = claim.text(0) == "packing" ? TaskKind::packing : TaskKind::run;
    t.params = claim.text(1);
    t.packing_id = claim.text(2);
    t.attempt = static_cast<int>(claim.int64(3));
    claim.reset();
    db_.prepare(fmt::format(
                    "INSERT OR REPLACE INTO attempt(task_id, attempt, engine_pid, started_at) "
                    "VALUES (?, ?, ?, {})",
                    kNow))
        .bind(1, id)
        .bind(2, t.attempt)
        .bind(3, me.pid)
        .run();
    return t;
  });
}

void Store::set_child(const std::string& task_id, int child_pid, const Owner& me) {
  db_.write([&] {
    auto st = db_.prepare("UPDATE task SET child_pid = ?1 WHERE id = ?2 AND " + owned_by_me("task", 3));
    bind_owner(st.bind(1, child_pid).bind(2, task_id), 3, me).run();
    db_.prepare("UPDATE attempt SET child_pid = ? WHERE task_id = ? AND ended_at IS NULL")
        .bind(1, child_pid).bind(2, task_id).run();
  });
}

void Store::heartbeat(const Owner& me, const std::vector<Progress>& progress) {
  db_.write([&] {
    auto beat = db_.prepare(fmt::format("UPDATE task SET heartbeat_at = {} WHERE status = 'running' AND {}",
                                        kNow, owned_by_me("task", 1)));
    bind_owner(beat, 1, me).run();
    auto st = db_.prepare("UPDATE task SET progress_t_s = ?1, progress_density = ?2, "
                          "progress_mean_z = ?3 WHERE id = ?4 AND " + owned_by_me("task", 5));
    for (const auto& p : progress)
      bind_owner(st.bind(1, p.t_s).bind(2, p.density).bind(3, p.mean_z).bind(4, p.task_id), 5, me).run();
  });
}

bool Store::finish_attempt(const ClaimedTask& t, const Owner& me, const AttemptOutcome& o,
                           const std::vector<Sample>* samples, const Summary* summary,
                           const ProvenanceInfo* prov, const std::string& artifact) {
  return db_.write([&] {
    // Only the owner may close its claim (a takeover may have happened meanwhile).
    auto own = db_.prepare("SELECT 1 FROM task WHERE id = ?1 AND status = 'running' AND " +
                           owned_by_me("task", 2));
    if (!bind_owner(own.bind(1, t.id), 2, me).step()) return false;
    own.reset();
    const bool failure = o.status == "failed" || o.status == "queued";
    db_.prepare(fmt::format(
                    "UPDATE attempt SET ended_at = {}, outcome = ?3, failure_class = ?4, "
                    "failure_message = ?5, exit_code = ?6, term_signal = ?7, stderr_tail = ?8, "
                    "resumed_from_step = ?9, wall_s = ?10, user_s = ?11, sys_s = ?12, "
                    "peak_rss_kb = ?13, child_pid = ?14 WHERE task_id = ?1 AND attempt = ?2",
                    kNow))
        .bind(1, t.id).bind(2, t.attempt).bind(3, o.status == "queued" ? "failed" : o.status)
        .bind(4, o.failure_class).bind(5, o.failure_message).bind(6, o.exit_code)
        .bind(7, o.term_signal).bind(8, o.stderr_tail).bind(9, o.resumed_from_step)
        .bind(10, o.wall_s).bind(11, o.user_s).bind(12, o.sys_s).bind(13, o.peak_rss_kb)
        .bind(14, o.child_pid).run();
    db_.prepare(fmt::format(
                    "UPDATE task SET status = ?2, failures = failures + ?3, failure_class = ?4, "
                    "failure_message = ?5, exit_code = ?6, term_signal = ?7, stderr_tail = ?8, "
                    "owner_pid = NULL, owner_start_ticks = NULL, owner_boot_id = NULL, "
                    "owner_host = NULL, child_pid = NULL, wall_s = wall_s + ?9, "
                    "finished_at = CASE WHEN ?2 IN ('done','failed') THEN {} ELSE NULL END, "
                    "artifact = coalesce(?10, artifact) WHERE id = ?1",
                    kNow))
        .bind(1, t.id).bind(2, o.status).bind(3, failure ? 1 : 0)
        .bind(4, o.failure_class.empty() ? std::optional<std::string>() : o.failure_class)
        .bind(5, o.failure_message.empty() ? std::optional<std::string>() : o.failure_message)
        .bind(6, o.exit_code).bind(7, o.term_signal)
        .bind(8, o.stderr_tail.empty() ? std::optional<std::string>() : o.stderr_tail)
        .bind(9, o.wall_s)
        .bind(10, artifact.empty() ? std::optional<std::string>() : artifact).run();

    if (samples) {
      // Idempotent: a run's curve is replaced as a whole, in this same transaction.
      db_.prepare("DELETE FROM sample WHERE run_id = ?").bind(1, t.id).run();
      std::string cols = "run_id, seq", marks = "?, ?";
      for_each_sample_field([&](const auto& field) { cols += std::string(", ") + field.name, marks += ", ?"; });
      auto ins = db_.prepare(fmt::format("INSERT INTO sample({}) VALUES ({})", cols, marks));
      long seq = 0;
      for (const auto& s : *samples) {
        ins.bind(1, t.id).bind(2, seq++);
        int col = 3;
        for_each_sample_field([&](const auto& field) {
          const auto& v = s.*field.member;
          if constexpr (std::decay_t<decltype(field)>::is_histogram)
            ins.bind(col++, nlohmann::json(v).dump());  // JSON array
          else
            ins.bind(col++, v);
        });
        ins.run();
      }
    }
    if (summary) {
      const auto& m = *summary;
      const auto oor = m.out_of_range_classes.counts();
      Statement ins = db_.prepare("INSERT OR REPLACE INTO run_summary VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)");
      ins.bind(1, t.id).bind(2, m.time_to_density_s[0]).bind(3, m.time_to_density_s[1])
          .bind(4, m.time_to_density_s[2]).bind(5, m.time_to_density_s[3])
          .bind(6, m.final_density).bind(7, m.final_mean_z).bind(8, m.final_time_s)
          .bind(9, m.steps)
          .bind(10, m.failure == Failure::none ? std::optional<std::string>()
                                               : to_string(m.failure))
          .bind(11, m.failure_message.empty() ? std::optional<std::string>() : m.failure_message)
          .bind(12, m.stop_reason).bind(13, m.out_of_range_fraction).bind(14, m.law_evaluations)
          .bind(15, m.cg_iterations_total).bind(16, m.neighbor_rebuilds).bind(17, m.solves)
          .bind(18, m.rejected_steps).bind(19, m.factorizations);
      for (std::size_t k = 0; k < oor.size(); ++k) ins.bind(static_cast<int>(20 + k), oor[k]);  // oor_* in kNames order
      ins.run();
    }
    if (prov) {
      const auto& p = *prov;
      db_.prepare(fmt::format(
                      "INSERT OR REPLACE INTO run_provenance(task_id, engine_version, "
                      "model_version, git_describe, source_dir, compiler, build_flags, host, "
                      "kernel, cpu_model, cpu_count, jobs, threads_per_run, seed, study, "
                      "study_sha256, attempts, wall_s, user_s, sys_s, peak_rss_kb, "
                      "sqlite_version, recorded_at, shard, slurm_job_id, slurm_array_task_id) "
                      "SELECT ?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,"
                      "?12,?13,?14,?15,?16, count(*), total(wall_s), total(user_s), "
                      "total(sys_s), max(peak_rss_kb), ?17, {}, ?18, ?19, ?20 FROM attempt "
                      "WHERE task_id = ?1",
                      kNow))
          .bind(1, t.id).bind(2, p.engine_version).bind(3, p.model_version)
          .bind(4, p.git_describe).bind(5, p.source_dir).bind(6, p.compiler)
          .bind(7, p.build_flags).bind(8, p.host).bind(9, p.kernel).bind(10, p.cpu_model)
          .bind(11, p.cpu_count).bind(12, p.jobs).bind(13, p.threads_per_run).bind(14, p.seed)
          .bind(15, p.study).bind(16, p.study_sha256).bind(17, p.sqlite_version)
          .bind(18, p.shard.empty() ? std::optional<std::string>() : p.shard)
          .bind(19, p.slurm_job_id.empty() ? std::optional<std::string>() : p.slurm_job_id)
          .bind(20, p.slurm_array_task_id.empty() ? std::optional<std::string>()
                                                  : p.slurm_array_task_id)
          .run();
    }
    return true;
  });
}

void Store::release_for_missing_packing(const ClaimedTask& run, const Owner& me) {
  db_.write([&] {
    // Only our own claim: a run taken over meanwhile keeps its attempt and its packing.
    auto st = db_.prepare("UPDATE task SET status = 'queued', attempts = attempts - 1, owner_pid = NULL, "
                          "owner_start_ticks = NULL, owner_boot_id = NULL, owner_host = NULL WHERE id = ?1 "
                          "AND " + owned_by_me("task", 2));
    bind_owner(st.bind(1, run.id), 2, me).run();
    if (db_.changes() == 0) return;
    db_.prepare("DELETE FROM attempt WHERE task_id = ? AND attempt = ?").bind(1, run.id).bind(2, run.attempt).run();
    db_.prepare("UPDATE task SET status = 'queued', artifact = NULL WHERE id = ? AND kind = 'packing'")
        .bind(1, run.packing_id).run();
  });
}

int Store::fail_runs_of_packing(const std::string& packing_id, const std::string& message) {
  return db_.write([&] {
    db_.prepare(fmt::format(
                    "UPDATE task SET status = 'failed', failure_class = 'packing_failed', "
                    "failure_message = ?, finished_at = {} WHERE kind = 'run' AND "
                    "packing_id = ? AND status IN ('queued','interrupted')",
                    kNow))
        .bind(1, message).bind(2, packing_id).run();
    return static_cast<int>(db_.changes());
  });
}

StatusCounts Store::counts(const std::string& study) {
  StatusCounts c;
  auto st = db_.prepare(
      "SELECT t.status, count(*) FROM member m JOIN task t ON t.id = m.run_id WHERE m.study = ? "
      "GROUP BY t.status");
  st.bind(1, study);
  while (st.step()) {
    std::string s = st.text(0);
    long n = static_cast<long>(st.int64(1));
    c.total += n;
    if (s == "done") c.done += n;
    else if (s == "running") c.running += n;
    else if (s == "failed") c.failed += n;
    else if (s == "queued") c.queued += n;
    else if (s == "interrupted") c.interrupted += n;
  }
  return c;
}

long Store::foreign_running(const std::string& study, const Owner& me) {
  // Runs (or the packings of queued runs) of this study that another live engine is running.
  auto st = db_.prepare(
      "SELECT count(*) FROM member m JOIN task r ON r.id = m.run_id "
      "LEFT JOIN task p ON p.id = r.packing_id WHERE m.study = ?1 AND "
      "((r.status = 'running' AND NOT (" + owned_by_me("r", 2) + ")) OR "
      " (r.status IN ('queued','interrupted') AND p.status = 'running' AND "
      "  NOT (" + owned_by_me("p", 2) + ")))");
  bind_owner(st.bind(1, study), 2, me);
  st.step();
  return static_cast<long>(st.int64(0));
}

std::optional<std::string> Store::packing_artifact(const std::string& packing_id) {
  auto st = db_.prepare("SELECT artifact FROM task WHERE id = ? AND status = 'done'");
  st.bind(1, packing_id);
  if (st.step() && !st.is_null(0)) return st.text(0);
  return std::nullopt;
}

std::vector<std::string> Store::verify() {
  std::vector<std::string> problems;
  {
    auto st = db_.prepare("PRAGMA integrity_check");
    while (st.step())
      if (st.text(0) != "ok") problems.push_back("integrity_check: " + st.text(0));
  }
  {
    auto st = db_.prepare("PRAGMA foreign_key_check");
    while (st.step()) problems.push_back("foreign_key_check: table " + st.text(0));
  }
  auto st = db_.prepare(
      "SELECT t.id, (SELECT count(*) FROM sample s WHERE s.run_id = t.id), "
      "(SELECT count(*) FROM run_summary s WHERE s.run_id = t.id), "
      "(SELECT count(*) FROM run_provenance p WHERE p.task_id = t.id) "
      "FROM task t WHERE t.kind = 'run' AND t.status = 'done'");
  while (st.step()) {
    if (st.int64(1) == 0) problems.push_back("run " + st.text(0) + " is done but has no curve");
    if (st.int64(2) == 0) problems.push_back("run " + st.text(0) + " is done but has no summary");
    if (st.int64(3) == 0) problems.push_back("run " + st.text(0) + " is done but has no provenance");
  }
  auto seq = db_.prepare(
      "SELECT run_id FROM sample GROUP BY run_id HAVING max(seq) + 1 <> count(*)");
  while (seq.step()) problems.push_back("run " + seq.text(0) + ": sample sequence has gaps");
  auto mono = db_.prepare(
      "SELECT DISTINCT a.run_id FROM sample a JOIN sample b ON b.run_id = a.run_id AND "
      "b.seq = a.seq + 1 WHERE b.t_s < a.t_s");
  while (mono.step()) problems.push_back("run " + mono.text(0) + ": sample times decrease");
  return problems;
}

int Store::interrupt_running(const std::string& why) {
  return db_.write([&] {
    db_.prepare(fmt::format(
                    "UPDATE attempt SET ended_at = {}, outcome = 'interrupted', failure_class = "
                    "'engine_lost' WHERE ended_at IS NULL AND task_id IN (SELECT id FROM task "
                    "WHERE status = 'running')",
                    kNow))
        .run();
    db_.prepare("UPDATE task SET status = 'interrupted', owner_pid = NULL, owner_start_ticks = NULL, "
                "owner_boot_id = NULL, owner_host = NULL, child_pid = NULL, failure_class = "
                "'engine_lost', failure_message = ? WHERE status = 'running'")
        .bind(1, why).run();
    return static_cast<int>(db_.changes());
  });
}

namespace {
void fsync_path(const fs::path& p, bool directory) {
  int fd = ::open(p.c_str(), directory ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

// A value as text that tells every stored value apart (doubles in shortest round-trip form).
std::string value_text(const Statement& st, int c) {
  switch (st.type(c)) {
    case SQLITE_NULL: return "N";
    case SQLITE_INTEGER: return "i" + std::to_string(st.int64(c));
    case SQLITE_FLOAT: return fmt::format("f{}", st.real(c));
    default: return "t" + std::to_string(st.text(c).size()) + ":" + st.text(c);
  }
}

nlohmann::json row_json(const Statement& st) {
  nlohmann::json j = nlohmann::json::object();
  for (int c = 0; c < st.columns(); ++c) {
    switch (st.type(c)) {
      case SQLITE_NULL: j[st.column_name(c)] = nullptr; break;
      case SQLITE_INTEGER: j[st.column_name(c)] = st.int64(c); break;
      case SQLITE_FLOAT: j[st.column_name(c)] = st.real(c); break;
      default: j[st.column_name(c)] = st.text(c);
    }
  }
  return j;
}

// What a run computed, in schema `sch`: its summary and its curve without the wall times (two
// executions of one run differ in those only).
std::string result_sha256(Db& db, const std::string& sch, const std::string& run_id) {
  std::string text;
  auto sum = db.prepare(fmt::format("SELECT * FROM {}.run_summary WHERE run_id = ?", sch));
  sum.bind(1, run_id);
  while (sum.step())
    for (int c = 0; c < sum.columns(); ++c) text += value_text(sum, c) + "|";
  auto smp = db.prepare(fmt::format("SELECT * FROM {}.sample WHERE run_id = ? ORDER BY seq", sch));
  smp.bind(1, run_id);
  while (smp.step()) {
    text += "\n";
    for (int c = 0; c < smp.columns(); ++c)
      if (smp.column_name(c) != "wall_s") text += value_text(smp, c) + "|";
  }
  return sha256_hex(text);
}

std::string relative_or_absolute(const fs::path& base, const fs::path& p) {
  auto a = fs::absolute(p).lexically_normal();
  auto r = a.lexically_relative(fs::absolute(base).lexically_normal());
  return r.empty() || *r.begin() == ".." ? a.string() : r.string();
}
}  // namespace

void Store::publish_to(const std::string& dest) {
  const fs::path d = fs::absolute(dest);
  const fs::path tmp = d.parent_path() / fmt::format(".{}.tmp-{}", d.filename().string(), getpid());
  std::error_code ec;
  fs::remove(tmp, ec);
  try {
    db_.prepare("VACUUM INTO ?").bind(1, tmp.string()).run();
    sqlite3* h = nullptr;
    int rc = sqlite3_open_v2(tmp.c_str(), &h, SQLITE_OPEN_READWRITE, nullptr);
    if (rc == SQLITE_OK) rc = sqlite3_exec(h, "PRAGMA journal_mode=DELETE", nullptr, nullptr, nullptr);
    if (rc != SQLITE_OK) {
      std::string msg = h ? sqlite3_errmsg(h) : sqlite3_errstr(rc);
      sqlite3_close_v2(h);
      throw std::runtime_error(fmt::format("{}: SQLite error {}: {}", tmp.string(), rc, msg));
    }
    sqlite3_close_v2(h);
    fsync_path(tmp, false);
    fs::rename(tmp, d);
    fsync_path(d.parent_path(), true);
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
}

std::vector<std::string> Store::quick_check() {
  std::vector<std::string> problems;
  auto st = db_.prepare("PRAGMA quick_check");
  while (st.step())
    if (st.text(0) != "ok") problems.push_back(st.text(0));
  return problems;
}

Store::MergeReport Store::merge_shard(const std::string& shard_path, const std::string& db_dir) {
  if (fs::exists(db_.path()) && fs::equivalent(shard_path, db_.path()))
    throw InputError(shard_path + ": is the database being merged into");
  MergeReport rep;
  db_.prepare("ATTACH DATABASE ? AS s").bind(1, shard_path).run();
  struct Detach {
    Db& db;
    ~Detach() {
      try { db.exec("DETACH DATABASE s"); } catch (...) {}
    }
  } detach{db_};
  // Tables are copied column by column (SELECT *): the shard must have this store's schema.
  if (const auto v = pragma_int(db_, "s.user_version"); v != kSchemaVersion)
    throw InputError(fmt::format("{}: schema version {}, the db merged into has {}; run `sinter "
                                 "campaign run` on the shard (or on the db) once to migrate it",
                                 shard_path, v, kSchemaVersion));
  const fs::path shard_dir = fs::absolute(shard_path).parent_path();
  const fs::path my_dir = fs::absolute(db_dir);
  db_.write([&] {
    // Studies: the first copy is kept; a shard of another version of the study file is noted.
    auto studies = db_.prepare(
        "SELECT s.name, s.file_sha256, m.file_sha256 FROM s.study s LEFT JOIN main.study m "
        "USING (name)");
    while (studies.step())
      if (!studies.is_null(2) && studies.text(1) != studies.text(2))
        rep.notes.push_back(fmt::format("study {}: file sha256 {} in {}, {} here (the earlier "
                                        "registration is kept)",
                                        studies.text(0), short_id(studies.text(1)), shard_path,
                                        short_id(studies.text(2))));
    // The earliest registration wins, whatever the order of the merges.
    db_.exec("INSERT INTO main.study SELECT * FROM s.study WHERE true ON CONFLICT(name) DO UPDATE "
             "SET path = excluded.path, file_sha256 = excluded.file_sha256, document = "
             "excluded.document, axis_names = excluded.axis_names, registered_at = "
             "excluded.registered_at, updated_at = excluded.updated_at WHERE "
             "(excluded.registered_at, excluded.updated_at, excluded.file_sha256) < "
             "(registered_at, updated_at, file_sha256)");
    db_.exec("INSERT OR IGNORE INTO main.member SELECT * FROM s.member");
    db_.exec("INSERT OR IGNORE INTO main.axis_value SELECT * FROM s.axis_value");

    auto rank = [](const std::string& status) { return status == "done" ? 3 : status == "failed" ? 2 : 1; };
    auto copy_task = [&](const std::string& id, bool replace) {
      for (const char* t : {"task", "attempt", "sample", "run_summary", "run_provenance"}) {
        const std::string key = std::string(t) == "task" ? "id"
                                : std::string(t) == "attempt" || std::string(t) == "run_provenance"
                                    ? "task_id" : "run_id";
        if (replace) db_.prepare(fmt::format("DELETE FROM main.{} WHERE {} = ?", t, key)).bind(1, id).run();
        db_.prepare(fmt::format("INSERT INTO main.{0} SELECT * FROM s.{0} WHERE {1} = ?", t, key))
            .bind(1, id).run();
      }
      // The copy is a snapshot: what ran then is no longer running anywhere we could know of.
      db_.prepare("UPDATE main.task SET status = 'interrupted', owner_pid = NULL, "
                  "owner_start_ticks = NULL, owner_boot_id = NULL, owner_host = NULL, "
                  "child_pid = NULL WHERE id = ? AND status = 'running'")
          .bind(1, id).run();
    };
    // Both copies of every task of the shard, read before anything changes.
    struct Pair {
      std::string id, kind, status[2], heartbeat[2], finished[2];  // [0] incoming, [1] here
      std::int64_t attempts[2] = {0, 0};
      bool present = false;
      std::optional<std::string> artifact;
    };
    std::vector<Pair> pairs;
    {
      auto st = db_.prepare(
          "SELECT s.id, s.kind, s.status, s.attempts, coalesce(s.heartbeat_at, ''), "
          "coalesce(s.finished_at, ''), m.status, m.attempts, coalesce(m.heartbeat_at, ''), "
          "coalesce(m.finished_at, ''), s.artifact FROM s.task s LEFT JOIN main.task m USING (id) "
          "ORDER BY s.kind, s.id");
      while (st.step()) {
        Pair p;
        p.id = st.text(0);
        p.kind = st.text(1);
        p.present = !st.is_null(6);
        for (int k = 0; k < 2; ++k) {
          p.status[k] = st.text(2 + 4 * k);
          p.attempts[k] = st.int64(3 + 4 * k);
          p.heartbeat[k] = st.text(4 + 4 * k);
          p.finished[k] = st.text(5 + 4 * k);
        }
        if (!st.is_null(10)) p.artifact = st.text(10);
        pairs.push_back(std::move(p));
      }
    }
    for (const auto& p : pairs) {
      const std::string& id = p.id;
      const bool packing = p.kind == "packing";
      const bool in_done = p.status[0] == "done";
      bool copy = false, replace = false;
      if (!p.present) {
        copy = true;
      } else if (p.status[1] == "done") {
        // Two done copies of one result: the earlier finished one is kept, in any merge order.
        const bool earlier = in_done && p.finished[0] < p.finished[1];
        if (packing) {
          replace = earlier;
        } else if (in_done && result_sha256(db_, "main", id) != result_sha256(db_, "s", id)) {
          auto sum = db_.prepare("SELECT * FROM s.run_summary WHERE run_id = ?");
          sum.bind(1, id);
          nlohmann::json summary = sum.step() ? row_json(sum) : nlohmann::json();
          auto pv = db_.prepare("SELECT * FROM s.run_provenance WHERE task_id = ?");
          pv.bind(1, id);
          nlohmann::json prov = pv.step() ? row_json(pv) : nlohmann::json();
          db_.prepare("INSERT OR IGNORE INTO main.merge_conflict VALUES (?, ?, ?, ?, ?, ?, ?)")
              .bind(1, id).bind(2, shard_path)
              .bind(3, prov.value("shard", nlohmann::json()).is_string() ? prov["shard"].get<std::string>() : "")
              .bind(4, result_sha256(db_, "main", id)).bind(5, result_sha256(db_, "s", id))
              .bind(6, summary.dump()).bind(7, prov.dump()).run();
          ++rep.conflicts;
          rep.conflict_runs.push_back(id);
        } else if (in_done) {
          replace = earlier;
          if (!replace) ++rep.runs_unchanged;
        } else {
          ++rep.runs_kept;
        }
      } else {
        // Neither done, or the incoming one done: the further one wins, ties keep what is here.
        auto key = [&](int k) {
          const std::string st = p.status[k] == "running" ? "interrupted" : p.status[k];
          return std::make_tuple(rank(st), p.attempts[k], p.heartbeat[k], p.finished[k]);
        };
        replace = key(0) > key(1);
        if (!replace && !packing) ++rep.runs_unchanged;
      }
      if (copy || replace) {
        copy_task(id, replace);
        if (packing) {
          if (p.artifact)
            db_.prepare("UPDATE main.task SET artifact = ? WHERE id = ?")
                .bind(1, relative_or_absolute(my_dir, shard_dir / *p.artifact))
                .bind(2, id).run();
          ++(replace ? rep.packings_replaced : rep.packings_added);
        } else {
          ++(replace ? rep.runs_replaced : rep.runs_added);
        }
      }
    }
    rebuild_runs_view();
  });
  return rep;
}

std::string Store::content_sha256() {
  return db_.read([&] {
    std::string text;
    std::vector<std::string> tables;
    auto st = db_.prepare("SELECT name FROM sqlite_schema WHERE type = 'table' AND name NOT LIKE "
                          "'sqlite_%' ORDER BY name");
    while (st.step()) tables.push_back(st.text(0));
    for (const auto& t : tables) {
      auto cols = db_.prepare("SELECT * FROM " + quote_ident(t) + " LIMIT 0");
      std::string order;
      for (int c = 1; c <= cols.columns(); ++c) order += (c > 1 ? "," : "") + std::to_string(c);
      text += "\n#" + t;
      auto rows = db_.prepare("SELECT * FROM " + quote_ident(t) + " ORDER BY " + order);
      while (rows.step()) {
        text += "\n";
        for (int c = 0; c < rows.columns(); ++c) text += value_text(rows, c) + "|";
      }
    }
    return sha256_hex(text);
  });
}

void copy_database(const std::string& from, const std::string& to) {
  sqlite3 *src = nullptr, *dst = nullptr;
  auto fail = [&](sqlite3* h, const std::string& where) {
    std::string msg = h ? sqlite3_errmsg(h) : "out of memory";
    sqlite3_close_v2(src);
    sqlite3_close_v2(dst);
    throw std::runtime_error(fmt::format("{}: SQLite: {}", where, msg));
  };
  if (sqlite3_open_v2(from.c_str(), &src, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) fail(src, from);
  if (sqlite3_open_v2(to.c_str(), &dst, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, nullptr) != SQLITE_OK)
    fail(dst, to);
  sqlite3_busy_timeout(src, 30000);
  sqlite3_backup* b = sqlite3_backup_init(dst, "main", src, "main");
  if (!b) fail(dst, to);
  int rc = sqlite3_backup_step(b, -1);
  sqlite3_backup_finish(b);
  if (rc != SQLITE_DONE) fail(dst, to + " (copying " + from + ")");
  sqlite3_close_v2(src);
  sqlite3_close_v2(dst);
}

std::string fmt_duration(double s) {
  if (!(s >= 0)) return "?";
  long t = static_cast<long>(s + 0.5);
  if (t >= 3600) return fmt::format("{}h{:02}m", t / 3600, (t % 3600) / 60);
  if (t >= 60) return fmt::format("{}m{:02}s", t / 60, t % 60);
  return fmt::format("{}s", t);
}

std::string status_text(const StatusCounts& c) {
  return fmt::format("done {}/{}  running {}  failed {}  queued {}", c.done, c.total, c.running,
                     c.failed, c.queued + c.interrupted);
}

}  // namespace sinter::campaign
