// The SQLite store: schema/migrations, concurrent creation, bad files, views, claims, takeover.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>
#include <sstream>

#include "sinter/campaign/export.hpp"
#include "sinter/campaign/provenance.hpp"
#include "sinter/campaign/store.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/sample_fields.hpp"
#include "test_campaign_util.hpp"

namespace fs = std::filesystem;
using namespace sinter;
using namespace sinter::campaign;
using sinter::campaign::testing::listing;
using sinter::campaign::testing::scalar;
using sinter::campaign::testing::TempDir;

namespace {

// A study built by hand (the store must not depend on the study file format).
Study tiny_study(const std::string& name, const std::vector<std::string>& axes, int runs) {
  Study s;
  s.name = name;
  s.path = "/nowhere/" + name + ".json";
  s.file_sha256 = sha256_hex(name);
  s.document = {{"name", name}};
  s.axis_names = axes;
  PackingSpec p;
  p.params = {{"seed", 7}, {"n_particles", 100}};
  p.id = sha256_hex("packing-" + name);
  s.packings.push_back(p);
  for (int k = 0; k < runs; ++k) {
    RunSpec r;
    r.study = name;
    for (std::size_t a = 0; a < axes.size(); ++a) r.axes[axes[a]] = k * 10 + static_cast<int>(a);
    r.params = {{"k", k}, {"study", name}};
    r.id = sha256_hex(name + std::to_string(k));
    r.ordinal = k;
    r.packing = p;
    s.runs.push_back(r);
  }
  return s;
}

// Claims the study's packing, records it done, and claims the first run (which needs it).
std::optional<ClaimedTask> packing_done_then_claim_run(Store& s, const std::string& study, const Owner& me) {
  auto p = s.claim_next(study, me);
  AttemptOutcome ok;
  ok.status = "done";
  EXPECT_TRUE(s.finish_attempt(*p, me, ok, nullptr, nullptr, nullptr, "x.sinp"));
  return s.claim_next(study, me);
}

Owner other_dead_owner() {
  pid_t pid = fork();
  if (pid == 0) _exit(0);
  int st = 0;
  waitpid(pid, &st, 0);
  Owner o = current_owner();
  o.pid = pid;  // reaped: no such process any more
  return o;
}

}  // namespace

TEST(Store, FreshDatabaseHasSchemaVersionWalAndViews) {
  TempDir t("store");
  Db db = Db::open(t.file("a.db"), OpenMode::read_write);
  EXPECT_EQ(scalar(db, "PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(scalar(db, "PRAGMA application_id"), kApplicationId);
  auto jm = db.prepare("PRAGMA journal_mode");
  ASSERT_TRUE(jm.step());
  EXPECT_EQ(jm.text(0), "wal");
  for (const char* v : {"runs", "curves", "summaries", "provenance", "packings", "attempts", "axes", "studies"})
    EXPECT_EQ(scalar(db, std::string("SELECT count(*) FROM sqlite_schema WHERE type='view' AND name='") + v + "'"), 1) << v;
  // Reopening applies no migration twice.
  Db again = Db::open(t.file("a.db"), OpenMode::read_write);
  EXPECT_EQ(scalar(again, "SELECT count(*) FROM sqlite_schema WHERE type='table' AND name='task'"), 1);
}

TEST(Store, SeveralProcessesCreatingOneFreshFileAtOnce) {
  TempDir t("store");
  const std::string path = t.file("race.db");
  const int n = 8;
  std::vector<pid_t> kids;
  for (int k = 0; k < n; ++k) {
    pid_t pid = fork();
    if (pid == 0) {
      try {
        Store s(Db::open(path, OpenMode::read_write));
        s.set_meta("writer" + std::to_string(k), "x");
        _exit(0);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "child %d: %s\n", k, e.what());
        _exit(1);
      }
    }
    kids.push_back(pid);
  }
  for (pid_t p : kids) {
    int st = 0;
    waitpid(p, &st, 0);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  }
  Db db = Db::open(path, OpenMode::read_only);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM meta WHERE key LIKE 'writer%'"), n);
  EXPECT_EQ(scalar(db, "PRAGMA user_version"), kSchemaVersion);
  auto st = db.prepare("PRAGMA integrity_check");
  ASSERT_TRUE(st.step());
  EXPECT_EQ(st.text(0), "ok");
}

TEST(Store, NonSqliteFileIsRefusedAndLeftUntouched) {
  TempDir t("store");
  const std::string path = t.file("notes.db");
  {
    std::ofstream f(path);
    f << "this is not a database, just some text that is long enough to be a page header.\n";
  }
  auto before = listing(t.path);
  try {
    Db::open(path, OpenMode::read_write);
    FAIL() << "opened a text file as a database";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not a readable SQLite database"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Db::open(path, OpenMode::read_only), InputError);
  EXPECT_EQ(listing(t.path), before);
}

TEST(Store, ForeignAndNewerDatabasesAreRefused) {
  TempDir t("store");
  {
    Db foreign;
    sqlite3* h = nullptr;
    sqlite3_open(t.file("foreign.db").c_str(), &h);
    sqlite3_exec(h, "CREATE TABLE x(a); PRAGMA user_version=3;", nullptr, nullptr, nullptr);
    sqlite3_close(h);
  }
  try {
    Db::open(t.file("foreign.db"), OpenMode::read_write);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a sinter campaign store"), std::string::npos) << e.what();
  }
  {
    Db db = Db::open(t.file("newer.db"), OpenMode::read_write);
    db.exec("PRAGMA user_version=" + std::to_string(kSchemaVersion + 1));
  }
  try {
    Db::open(t.file("newer.db"), OpenMode::read_write);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("newer"), std::string::npos) << e.what();
  }
}

TEST(Store, ReadOnlyOpenNeverWritesOrCreates) {
  TempDir t("store");
  EXPECT_THROW(Db::open(t.file("missing.db"), OpenMode::read_only), InputError);
  EXPECT_FALSE(fs::exists(t.file("missing.db")));
  { Store s(Db::open(t.file("a.db"), OpenMode::read_write)); s.set_meta("k", "v"); }
  Db ro = Db::open(t.file("a.db"), OpenMode::read_only);
  EXPECT_THROW(ro.exec("INSERT INTO meta VALUES ('x','y')"), std::runtime_error);
  std::ostringstream out;
  EXPECT_THROW(run_query(t.file("a.db"), "DELETE FROM meta", out), InputError);
  EXPECT_EQ(run_query(t.file("a.db"), "SELECT value FROM meta WHERE key='k'", out), 1);
  EXPECT_EQ(out.str(), "value\nv\n");
}

TEST(Store, UnwritableOrMissingDirectoryGivesAClearError) {
  TempDir t("store");
  { std::ofstream f(t.file("plain.txt")); f << "x"; }
  auto before = listing(t.path);
  const std::string under_file = t.file("plain.txt") + "/a.db";
  try {
    Db::open(under_file, OpenMode::read_write);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(under_file), std::string::npos) << e.what();
  }
  EXPECT_EQ(listing(t.path), before);
  // Root writes anywhere, so as root the read-only case runs in a child that drops to nobody.
  fs::create_directories(t.path / "ro");
  fs::permissions(t.path / "ro", fs::perms::owner_read | fs::perms::owner_exec);
  const std::string ro_db = (t.path / "ro" / "a.db").string();
  const bool as_root = geteuid() == 0;
  if (as_root) {
    const uid_t nobody = 65534;
    ASSERT_EQ(::chown((t.path / "ro").c_str(), nobody, nobody), 0);
    fs::permissions(t.path, fs::perms::owner_all | fs::perms::others_exec);  // let nobody in
  }
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (as_root && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(3);
    try {
      Db::open(ro_db, OpenMode::read_write);
      _exit(1);
    } catch (const InputError& e) {
      // "<dir>: not writable (Permission denied)": the directory is what to fix.
      _exit(std::string(e.what()).find((t.path / "ro").string()) != std::string::npos ? 0 : 2);
    }
  }
  int st = 0;
  waitpid(pid, &st, 0);
  fs::permissions(t.path / "ro", fs::perms::owner_all);
  ASSERT_TRUE(WIFEXITED(st));
  if (WEXITSTATUS(st) == 3) GTEST_SKIP() << "cannot drop root to uid 65534 for the read-only case";
  EXPECT_EQ(WEXITSTATUS(st), 0) << "1: opened a db in a read-only directory; 2: error without the path";
  EXPECT_FALSE(fs::exists(ro_db));
}

TEST(Store, NetworkFilesystemsAreRecognised) {
  EXPECT_EQ(network_filesystem_name(0x6969), "nfs");
  EXPECT_EQ(network_filesystem_name(0x0BD00BD0), "lustre");
  EXPECT_EQ(network_filesystem_name(0x47504653), "gpfs");
  EXPECT_EQ(network_filesystem_name(static_cast<long>(0xFF534D42UL)), "cifs");
  EXPECT_EQ(network_filesystem_name(0xEF53), "");   // ext4
  EXPECT_EQ(network_filesystem_name(0x58465342), "");  // xfs
  EXPECT_EQ(network_filesystem_name(0x01021994), "");  // tmpfs
}

TEST(Store, RunsViewHasOneColumnPerAxisOfEveryStudy) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0", "variant"}, 3));
  s.register_study(tiny_study("beta", {"Z0", "seed"}, 2));
  auto& db = s.db();
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs"), 5);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs WHERE study='alpha' AND variant IS NOT NULL"), 3);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs WHERE study='beta' AND variant IS NULL AND seed IS NOT NULL"), 2);
  EXPECT_EQ(scalar(db, "SELECT Z0 FROM runs WHERE study='alpha' AND ordinal=2"), 20);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM axes WHERE study='alpha'"), 6);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM packings"), 2);
  EXPECT_EQ(scalar(db, "SELECT seed FROM packings LIMIT 1"), 7);
  // Registering again is idempotent.
  s.register_study(tiny_study("alpha", {"Z0", "variant"}, 3));
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs"), 5);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM task WHERE kind='run'"), 5);
}

TEST(Store, ClaimsArePackingFirstExclusiveAndTakenOverFromDeadEngines) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 2));
  Owner me = current_owner();
  auto p = s.claim_next("alpha", me);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->kind, TaskKind::packing);
  EXPECT_EQ(p->attempt, 1);
  // The runs wait for their packing: nothing else is claimable now.
  EXPECT_FALSE(s.claim_next("alpha", me));
  AttemptOutcome done;
  done.status = "done";
  EXPECT_TRUE(s.finish_attempt(*p, me, done, nullptr, nullptr, nullptr, "packings/x.sinp"));
  EXPECT_EQ(s.packing_artifact(p->id).value_or(""), "packings/x.sinp");

  Owner dead = other_dead_owner();
  auto r1 = s.claim_next("alpha", dead);
  ASSERT_TRUE(r1);
  EXPECT_EQ(r1->kind, TaskKind::run);
  auto r2 = s.claim_next("alpha", me);
  ASSERT_TRUE(r2);
  EXPECT_NE(r1->id, r2->id);
  EXPECT_FALSE(s.claim_next("alpha", me));
  // The dead owner's claim is recognised (no manual unlock) and becomes claimable again.
  EXPECT_EQ(s.take_over_dead(me), 1);
  auto again = s.claim_next("alpha", me);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->id, r1->id);
  EXPECT_EQ(again->attempt, 2);
  // A live owner's claim is left alone.
  EXPECT_EQ(s.take_over_dead(other_dead_owner()), 0);
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM attempts WHERE failure_class='engine_lost'"), 1);
}

// Longest expected first: a packing counts with its longest run, a run only once its packing is
// done, and the store's own history (seconds per particle of finished tasks) replaces the
// built-in rates as soon as there is any.
TEST(Store, ClaimsLongestExpectedFirstAndEstimatesTheRest) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  Study st;
  st.name = "sizes";
  st.path = "/nowhere/sizes.json";
  st.file_sha256 = sha256_hex("sizes");
  st.document = {{"name", "sizes"}};
  st.axis_names = {"case"};
  const std::vector<std::pair<int, std::string>> cases = {{100, "mono"}, {1000, "lognormal"}, {500, "mono"}};
  for (std::size_t k = 0; k < cases.size(); ++k) {
    PackingSpec p;
    p.params = {{"seed", 7}, {"n_particles", cases[k].first}, {"distribution", cases[k].second}, {"target_z", 4}};
    p.id = sha256_hex("packing-" + std::to_string(k));
    st.packings.push_back(p);
    RunSpec r;
    r.study = "sizes";
    r.axes["case"] = static_cast<int>(k);
    r.params = {{"k", static_cast<int>(k)}};
    r.id = sha256_hex("run-" + std::to_string(k));
    r.packing = p;
    st.runs.push_back(r);
  }
  s.register_study(st);
  const Owner me = current_owner();
  // Built-in rates: the log-normal 1,000 first, then the mono 500, then the mono 100.
  const auto expected = s.expected_costs("sizes");
  ASSERT_EQ(expected.size(), 6u);
  auto first = s.claim_next("sizes", me);
  auto second = s.claim_next("sizes", me);
  ASSERT_TRUE(first && second);
  EXPECT_EQ(first->id, st.packings[1].id);
  EXPECT_EQ(second->id, st.packings[2].id);
  // The big packing done (in 50 s: 0.05 s per particle for log-normal packings from now on):
  // its run outranks the small packing.
  AttemptOutcome done;
  done.status = "done";
  done.wall_s = 50;
  ASSERT_TRUE(s.finish_attempt(*first, me, done, nullptr, nullptr, nullptr, "big.sinp"));
  auto third = s.claim_next("sizes", me);
  ASSERT_TRUE(third);
  EXPECT_EQ(third->id, st.runs[1].id);
  // Left: packing 0 and runs 0 and 2 (queued), packing 2 and run 1 (running). On one slot the
  // ETA is their built-in expectations (mono packing 1e-3 s and run 2e-3 s per particle; a
  // log-normal run 1e-2), less what the running ones have used (under a second here).
  const double all = 100 * 1e-3 + 100 * 2e-3 + 500 * 2e-3 + 500 * 1e-3 + 1000 * 1e-2;
  const auto eta = s.eta_s("sizes", 1);
  ASSERT_TRUE(eta);
  EXPECT_LE(*eta, all);
  EXPECT_GT(*eta, all - 3.0);  // the two running tasks started within the last second or so
  EXPECT_NEAR(*s.eta_s("sizes", 2), *eta / 2, 1e-9 + 0.01 * *eta);
}

// A claim made by an earlier process with the same pid and boot id (pid reused) is not ours:
// closing it must record nothing and say so, so that the caller keeps the run's files.
TEST(Store, FinishingAClaimTakenOverRecordsNothing) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 1));
  const Owner me = current_owner();
  Owner earlier = me;
  earlier.start_ticks -= 1;  // same pid and boot, another process: dead for take_over_dead
  auto run = packing_done_then_claim_run(s, "alpha", earlier);
  ASSERT_TRUE(run);
  // Nor does any other write of an owner touch that claim, and it counts as another engine's.
  s.db().exec("UPDATE task SET heartbeat_at = '2000-01-01T00:00:00Z' WHERE id = '" + run->id + "'");
  s.heartbeat(me, {{run->id, 60.0, 0.7, 6.0}});
  s.set_child(run->id, 4242, me);
  s.release_for_missing_packing(*run, me);
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM task WHERE id = '" + run->id + "' AND status = 'running' "
                           "AND attempts = 1 AND heartbeat_at = '2000-01-01T00:00:00Z' AND "
                           "progress_density IS NULL AND child_pid IS NULL"), 1);
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM attempt WHERE task_id = '" + run->id + "'"), 1);
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM task WHERE kind = 'packing' AND status = 'done'"), 1);
  EXPECT_EQ(s.foreign_running("alpha", me), 1);
  EXPECT_EQ(s.foreign_running("alpha", earlier), 0);
  EXPECT_EQ(s.take_over_dead(me), 1);
  auto mine = s.claim_next("alpha", me);
  ASSERT_TRUE(mine);
  EXPECT_EQ(mine->id, run->id);
  AttemptOutcome ok;
  ok.status = "done";
  std::vector<Sample> samples(3);
  Summary sum;
  EXPECT_FALSE(s.finish_attempt(*run, earlier, ok, &samples, &sum, nullptr));
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM sample"), 0);
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM runs WHERE status = 'running' AND attempts = 2"), 1);
  EXPECT_TRUE(s.finish_attempt(*mine, me, ok, &samples, &sum, nullptr));
  EXPECT_EQ(scalar(s.db(), "SELECT count(*) FROM sample"), 3);
}

TEST(Store, FinishedRunGoesInWithCurveSummaryAndProvenanceInOneTransaction) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 1));
  Owner me = current_owner();
  auto r = packing_done_then_claim_run(s, "alpha", me);
  ASSERT_TRUE(r);
  AttemptOutcome ok;
  ok.status = "done";
  std::vector<Sample> samples(5);
  for (int k = 0; k < 5; ++k) {
    samples[k].step = k * 10;
    samples[k].t_s = 60.0 * k;
    samples[k].density = 0.6 + 0.05 * k;
    samples[k].mean_z = 5 + k;
  }
  Summary sum;
  sum.time_to_density_s = {120, 180, std::nan(""), std::nan("")};
  sum.final_density = 0.8;
  sum.final_mean_z = 9;
  sum.stop_reason = "density";
  sum.out_of_range_classes = {1, 2, 3, 4, 5, 6};
  ProvenanceInfo prov = engine_provenance(2, 1);
  prov.seed = 7;
  ok.wall_s = 1.5;
  ok.user_s = 1.25;
  ok.peak_rss_kb = 1234;
  EXPECT_TRUE(s.finish_attempt(*r, me, ok, &samples, &sum, &prov));
  auto& db = s.db();
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM curves WHERE run_id='" + r->id + "'"), 5);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM summaries WHERE time_to_080_s IS NULL AND time_to_070_s = 120"), 1);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM summaries WHERE oor_held = 1 AND oor_no_lattice = 2 AND "
                       "oor_below_sc = 3 AND oor_below_bcc = 4 AND oor_above = 5 AND oor_other = 6"), 1);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs WHERE status='done'"), 1);
  EXPECT_EQ(scalar(db, "SELECT seed FROM provenance"), 7);
  EXPECT_EQ(scalar(db, "SELECT peak_rss_kb FROM provenance"), 1234);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM provenance WHERE cpu_count > 0 AND host <> '' AND "
                       "study_sha256 IS NOT NULL AND git_describe IS NOT NULL"), 1);
  EXPECT_TRUE(s.verify().empty());
  // verify() notices a done run without its curve.
  db.exec("DELETE FROM sample");
  auto problems = s.verify();
  ASSERT_EQ(problems.size(), 1u);
  EXPECT_NE(problems[0].find("no curve"), std::string::npos);
}

// A child's summary reaches the engine as JSON: the out-of-range classes each under its own key;
// a result without them (a child of an older build) is refused, not read as zeros.
TEST(RunResult, SummaryJsonCarriesTheOutOfRangeClasses) {
  Summary sum;
  sum.out_of_range_classes = {1, 2, 3, 4, 5, 6};
  const nlohmann::json j = nlohmann::json::parse(to_json(sum).dump());
  const OutOfRangeClasses c = summary_from_json(j).out_of_range_classes;
  EXPECT_EQ((std::array<long, 6>{c.held, c.no_lattice, c.below_sc, c.below_bcc, c.above, c.other}),
            (std::array<long, 6>{1, 2, 3, 4, 5, 6}));
  nlohmann::json old = j;
  old.erase("oor_other");
  EXPECT_THROW(summary_from_json(old), nlohmann::json::exception);
}

// Every field of the list (sinter/sample_fields.hpp) goes into the store and comes back out of
// `curves` exactly (doubles as REAL, integers as INTEGER, the histogram as a JSON array).
TEST(Store, CurvesGiveBackEveryFieldOfASample) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 1));
  const Owner me = current_owner();
  auto r = packing_done_then_claim_run(s, "alpha", me);
  ASSERT_TRUE(r);
  Sample in;
  int k = 0;
  for_each_sample_field([&](const auto& field) {
    auto& v = in.*field.member;
    ++k;
    if constexpr (std::decay_t<decltype(field)>::is_histogram)
      for (std::size_t b = 0; b < v.size(); ++b) v[b] = static_cast<int>(100 + b);
    else
      v = static_cast<std::decay_t<decltype(v)>>(k + 0.25);  // integers: k
  });
  AttemptOutcome ok;
  ok.status = "done";
  Summary sum;
  const std::vector<Sample> samples{in};
  ASSERT_TRUE(s.finish_attempt(*r, me, ok, &samples, &sum, nullptr));
  auto st = s.db().prepare("SELECT * FROM curves");
  ASSERT_TRUE(st.step());
  std::map<std::string, int> col;
  for (int c = 0; c < st.columns(); ++c) col[st.column_name(c)] = c;
  for_each_sample_field([&](const auto& field) {
    ASSERT_TRUE(col.count(field.name)) << field.name << " missing from curves";
    const int c = col[field.name];
    const auto& v = in.*field.member;
    using T = std::decay_t<decltype(v)>;
    if constexpr (std::decay_t<decltype(field)>::is_histogram)
      EXPECT_EQ(nlohmann::json::parse(st.text(c)).get<T>(), v) << field.name;
    else if constexpr (std::is_floating_point_v<T>)
      EXPECT_EQ(st.real(c), v) << field.name;
    else
      EXPECT_EQ(st.int64(c), v) << field.name;
  });
}

// A store of schema version 3 (before background_drag_N_s_m had a column, and the summaries'
// oor_* columns of version 5): read-only it shows the columns as NULL and changes nothing;
// `campaign run` (read-write) migrates it to the current version, its samples and summaries kept
// (NULL in the new columns), and a run finished afterwards has values there; a merge refuses it
// as a shard until then.
TEST(Store, VersionThreeStoreIsReadableAndMigrates) {
  TempDir t("store");
  const std::string path = t.file("v3.db");
  const Owner me = current_owner();
  std::optional<ClaimedTask> second;
  {
    Store s(Db::open(path, OpenMode::read_write));
    s.register_study(tiny_study("alpha", {"Z0"}, 2));
    auto r = packing_done_then_claim_run(s, "alpha", me);
    AttemptOutcome ok;
    ok.status = "done";
    Summary sum;
    sum.out_of_range_classes = {1, 2, 3, 4, 5, 6};  // dropped with the columns below
    std::vector<Sample> samples(2);
    samples[1].density = 0.7;
    ASSERT_TRUE(s.finish_attempt(*r, me, ok, &samples, &sum, nullptr));
    second = s.claim_next("alpha", me);
    ASSERT_TRUE(second);
    // Back to version 3 as it was: the columns dropped, the views of migrations 1 and 2.
    s.db().exec(R"sql(
DROP VIEW curves;
ALTER TABLE sample DROP COLUMN background_drag_N_s_m;
CREATE VIEW curves AS
  SELECT run_id, seq, step, t_s, temperature_K, density, mean_z, box_m, strain_rate_1_s,
         neck_ratio_mean, neck_ratio_sd, contacts, contacts_formed, contacts_lost,
         solver_iterations, solver_residual, inertia_ratio, out_of_range_fraction, wall_s,
         z_histogram
  FROM sample;
DROP VIEW summaries;
ALTER TABLE run_summary DROP COLUMN oor_held;
ALTER TABLE run_summary DROP COLUMN oor_no_lattice;
ALTER TABLE run_summary DROP COLUMN oor_below_sc;
ALTER TABLE run_summary DROP COLUMN oor_below_bcc;
ALTER TABLE run_summary DROP COLUMN oor_above;
ALTER TABLE run_summary DROP COLUMN oor_other;
CREATE VIEW summaries AS
  SELECT s.run_id, t.status, s.time_to_070_s, s.time_to_075_s, s.time_to_080_s, s.time_to_085_s,
         s.final_density, s.final_mean_z, s.final_time_s, s.steps, s.failure_class,
         s.failure_message, s.stop_reason, s.out_of_range_fraction, s.law_evaluations,
         s.cg_iterations_total, s.neighbor_rebuilds, s.solves, s.rejected_steps, s.factorizations
  FROM run_summary s JOIN task t ON t.id = s.run_id;
PRAGMA user_version=3;
)sql");
  }
  const std::string oor_null = "SELECT count(*) FROM summaries WHERE oor_held IS NULL AND oor_no_lattice IS NULL AND oor_below_sc IS NULL AND "
                               "oor_below_bcc IS NULL AND oor_above IS NULL AND oor_other IS NULL";
  {
    Db ro = Db::open(path, OpenMode::read_only);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM curves WHERE background_drag_N_s_m IS NULL"), 2);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM curves WHERE density = 0.7"), 1);
    EXPECT_EQ(scalar(ro, oor_null), 1);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM summaries WHERE status = 'done'"), 1);
    EXPECT_EQ(scalar(ro, "PRAGMA user_version"), 3);
    Db main_db = Db::open(t.file("main.db"), OpenMode::read_write);
    Store into(std::move(main_db));
    try {
      into.merge_shard(path, t.path.string());
      FAIL() << "a version-3 shard was merged";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("schema version 3"), std::string::npos) << e.what();
    }
  }
  Store rw(Db::open(path, OpenMode::read_write));
  EXPECT_EQ(scalar(rw.db(), "PRAGMA user_version"), kSchemaVersion);
  EXPECT_EQ(scalar(rw.db(), "SELECT count(*) FROM sample WHERE background_drag_N_s_m IS NULL"), 2);
  EXPECT_EQ(scalar(rw.db(), "SELECT count(*) FROM curves WHERE density = 0.7"), 1);
  EXPECT_EQ(scalar(rw.db(), "SELECT count(*) FROM pragma_table_info('curves')"), kSampleFieldCount + 2);
  EXPECT_EQ(scalar(rw.db(), oor_null), 1);
  AttemptOutcome ok;
  ok.status = "done";
  Summary sum;
  sum.out_of_range_classes = {6, 7, 8, 9, 10, 11};
  const std::vector<Sample> samples(1);
  ASSERT_TRUE(rw.finish_attempt(*second, me, ok, &samples, &sum, nullptr));
  EXPECT_EQ(scalar(rw.db(), oor_null), 1);  // the old run's
  EXPECT_EQ(scalar(rw.db(), "SELECT oor_held + 10 * oor_no_lattice + 100 * oor_below_sc + 1000 * oor_below_bcc + "
                            "10000 * oor_above + 100000 * oor_other FROM summaries WHERE run_id = '" + second->id + "'"),
            6 + 70 + 800 + 9000 + 100000 + 1100000);
}

TEST(Store, RetryableFailureRequeuesAndNonRetryableFailsTheRunsOfAPacking) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 2));
  Owner me = current_owner();
  auto p = s.claim_next("alpha", me);
  AttemptOutcome retry;
  retry.status = "queued";
  retry.failure_class = "signal";
  EXPECT_TRUE(s.finish_attempt(*p, me, retry, nullptr, nullptr, nullptr));
  auto p2 = s.claim_next("alpha", me);
  ASSERT_TRUE(p2);
  EXPECT_EQ(p2->id, p->id);
  EXPECT_EQ(p2->attempt, 2);
  AttemptOutcome bad;
  bad.status = "failed";
  bad.failure_class = "bad_input";
  EXPECT_TRUE(s.finish_attempt(*p2, me, bad, nullptr, nullptr, nullptr));
  EXPECT_EQ(s.fail_runs_of_packing(p->id, "unreachable Z"), 2);
  EXPECT_FALSE(s.claim_next("alpha", me));
  auto c = s.counts("alpha");
  EXPECT_EQ(c.failed, 2);
  EXPECT_EQ(scalar(s.db(), "SELECT failures FROM task WHERE id='" + p->id + "'"), 2);
}

TEST(Store, PruneForgetsAStudyAndDeletesOnlyUnfinishedTasksNoStudyNeeds) {
  TempDir t("store");
  Store s(Db::open(t.file("a.db"), OpenMode::read_write));
  s.register_study(tiny_study("alpha", {"Z0"}, 2));
  s.register_study(tiny_study("beta", {"Z0"}, 2));
  auto& db = s.db();
  Owner me = current_owner();
  // alpha: its packing and one run done; beta: one run claimed by an engine that is alive (me).
  auto r = packing_done_then_claim_run(s, "alpha", me);
  ASSERT_TRUE(r);
  AttemptOutcome ok;
  ok.status = "done";
  std::vector<Sample> samples(2);
  samples[1].t_s = 60;
  Summary sum;
  sum.stop_reason = "density";
  ProvenanceInfo prov = engine_provenance(1, 1);
  EXPECT_TRUE(s.finish_attempt(*r, me, ok, &samples, &sum, &prov));
  auto pb = s.claim_next("beta", me);
  ASSERT_TRUE(pb);
  const std::int64_t tasks = scalar(db, "SELECT count(*) FROM task");
  // A running task: refused, nothing changed.
  try {
    s.prune("alpha");
    ADD_FAILURE() << "prune with a running task must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is running"), std::string::npos) << e.what();
  }
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM study"), 2);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM member"), 4);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM task"), tasks);
  AttemptOutcome paused;
  paused.status = "interrupted";
  EXPECT_TRUE(s.finish_attempt(*pb, me, paused, nullptr, nullptr, nullptr));
  // An unknown study: refused with the known names, nothing changed.
  try {
    s.prune("gamma");
    ADD_FAILURE() << "an unknown study must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no study named 'gamma' (studies: alpha, beta)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM member"), 4);

  const Store::Pruned a = s.prune("alpha");
  EXPECT_EQ(r->id, sha256_hex("alpha0"));
  EXPECT_EQ(a.runs, std::vector<std::string>{sha256_hex("alpha1")});  // queued, in no study now
  EXPECT_TRUE(a.packings.empty());  // alpha's packing is done: kept
  EXPECT_EQ(a.done_runs_kept, 1);   // alpha's done run is a result: kept
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM study WHERE name = 'alpha'"), 0);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs"), 2);  // beta's, with the view rebuilt
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM task WHERE id = '" + r->id + "' AND status = 'done'"), 1);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM curves WHERE run_id = '" + r->id + "'"), 2);
  // An edited study leaves its dropped runs behind; prune without a study deletes them, and
  // then the packing no run needs (beta's, not done).
  s.register_study(tiny_study("beta", {"Z0"}, 1));
  Study empty = tiny_study("beta", {"Z0"}, 0);
  s.register_study(empty);
  const Store::Pruned b = s.prune("");
  EXPECT_EQ(b.runs.size(), 2u);
  EXPECT_EQ(b.packings, std::vector<std::string>{sha256_hex("packing-beta")});
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM task WHERE kind = 'run'"), 1);  // the done one
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM attempt WHERE task_id = '" + pb->id + "'"), 0);  // had one
  EXPECT_TRUE(s.verify().empty());
}

TEST(Export, CsvFieldsAreQuotedPerRfc4180) {
  EXPECT_EQ(csv_field("plain"), "plain");
  EXPECT_EQ(csv_field("a,b"), "\"a,b\"");
  EXPECT_EQ(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
  EXPECT_EQ(csv_field("two\nlines"), "\"two\nlines\"");
}

TEST(Provenance, OwnerLivenessUsesPidStartTimeAndBootId) {
  Owner me = current_owner();
  EXPECT_TRUE(owner_alive(me));
  Owner other_boot = me;
  other_boot.boot_id = "00000000-0000-0000-0000-000000000000";
  EXPECT_FALSE(owner_alive(other_boot));
  Owner reused = me;
  reused.start_ticks += 1;  // same pid, another process (pid reuse)
  EXPECT_FALSE(owner_alive(reused));
  EXPECT_FALSE(owner_alive(other_dead_owner()));
}
