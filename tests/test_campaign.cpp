// The `sinter campaign` CLI end to end on tiny real campaigns: bad input changes nothing, readers
// during a campaign, two engines on one db, timeouts resumed from checkpoints, query/export/plot.
#include <algorithm>
#include <atomic>

#include "sinter/campaign/store.hpp"
#include "sinter/campaign/study.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign;
using namespace sinter::campaign::testing;

namespace {

void expect_error_naming(const Result& r, const std::string& path) {
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find(path), std::string::npos) << "error does not name " << path << ":\n" << r.err;
}

}  // namespace

TEST(CampaignCli, MalformedStudyOrUnknownKeyChangesNothing) {
  TempDir t("badstudy");
  const std::string broken = t.file("broken.json"), unknown = t.file("unknown.json");
  write_text(broken, "{\"name\": \"x\", \"setups\": {");
  std::string doc = tiny_study_json("u");
  doc.insert(doc.rfind('}'), ", \"surprise\": 1");
  write_text(unknown, doc);
  const auto before = listing(t.path);
  for (const auto& study : {broken, unknown}) {
    auto r = run_sinter({"campaign", "run", study, "--db", t.file("x.db")}, t.path.parent_path());
    expect_error_naming(r, study);
    auto p = run_sinter({"campaign", "plan", study}, t.path.parent_path());
    expect_error_naming(p, study);
  }
  auto u = run_sinter({"campaign", "plan", unknown}, t.path.parent_path());
  EXPECT_NE(u.err.find("surprise"), std::string::npos) << u.err;
  EXPECT_EQ(listing(t.path), before);
  EXPECT_FALSE(fs::exists(t.file("x.db")));
}

TEST(CampaignCli, UnwritableOrCorruptDbGivesAClearErrorAndChangesNothing) {
  TempDir t("baddb");
  const std::string study = t.file("s.json");
  write_text(study, tiny_study_json("s"));
  write_text(t.file("plain.txt"), "a file, not a directory");
  const std::string text_db = t.file("text.db"), binary_db = t.file("binary.db");
  write_text(text_db, std::string(200, 'x') + "\nnot an SQLite file\n");
  {
    std::string junk(8192, '\0');
    for (std::size_t k = 0; k < junk.size(); ++k) junk[k] = static_cast<char>((k * 2654435761u) >> 13);
    std::ofstream(binary_db, std::ios::binary) << junk;
  }
  const auto before = listing(t.path);
  const std::string under_file = t.file("plain.txt") + "/c.db";
  expect_error_naming(run_sinter({"campaign", "run", study, "--db", under_file}, t.path.parent_path()),
                      under_file);
  for (const auto& db : {text_db, binary_db}) {
    expect_error_naming(run_sinter({"campaign", "run", study, "--db", db}, t.path.parent_path()), db);
    expect_error_naming(run_sinter({"campaign", "status", "--db", db}, t.path.parent_path()), db);
    expect_error_naming(run_sinter({"campaign", "verify", "--db", db}, t.path.parent_path()), db);
    expect_error_naming(run_sinter({"query", db, "SELECT 1"}, t.path.parent_path()), db);
    expect_error_naming(run_sinter({"export", db, "--format", "csv", "--out", t.file("csv")}, t.path.parent_path()), db);
    expect_error_naming(run_sinter({"plot", db, "--out", t.file("fig")}, t.path.parent_path()), db);
  }
  expect_error_naming(run_sinter({"query", t.file("missing.db"), "SELECT 1"}, t.path.parent_path()),
                      t.file("missing.db"));
  EXPECT_EQ(listing(t.path), before);
}

// Readers (the CLI and a direct read-only connection) query all along a campaign: no reader
// errors, the engine finishes normally.
TEST(CampaignCli, ReadersDuringACampaignNeverFailAndNeverBreakTheWriter) {
  TempDir t("readers");
  const std::string study = t.file("r.json"), db = t.file("r.db");
  write_text(study, tiny_study_json("r", 1, 0.84));
  pid_t engine = spawn_sinter({"campaign", "run", study, "--db", db, "--jobs", "2", "--checkpoint-s", "0.2"},
                              t.file("out.txt"), t.file("err.txt"));
  int status = 0, cli_reads = 0, direct_reads = 0;
  bool ended = false;
  while (!ended) {
    ended = waitpid(engine, &status, WNOHANG) == engine;
    if (!fs::exists(db)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    try {
      Db ro = Db::open(db, OpenMode::read_only);
      ro.read([&] {
        // Sample counts always match the runs recorded done (one transaction per run).
        EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs r WHERE status = 'done' AND NOT EXISTS "
                             "(SELECT 1 FROM curves c WHERE c.run_id = r.run_id)"), 0);
      });
      ++direct_reads;
    } catch (const sinter::InputError& e) {
      // Only before the schema exists (the very first moments).
      EXPECT_NE(std::string(e.what()).find("empty database"), std::string::npos) << e.what();
    }
    auto q = run_sinter({"query", db, "SELECT status, count(*) FROM runs GROUP BY status"}, t.path);
    auto s = run_sinter({"campaign", "status", "--db", db}, t.path);
    if (q.exit_code == 0 && s.exit_code == 0) cli_reads += 2;
    else if (q.err.find("empty database") == std::string::npos && s.err.find("no study") == std::string::npos)
      ADD_FAILURE() << "reader failed during the campaign:\n" << q.err << s.err;
  }
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << slurp(t.file("err.txt"));
  EXPECT_GT(cli_reads, 4);
  EXPECT_GT(direct_reads, 2);
  expect_campaign_complete(db, t.path / "r.work", 4);
}

// Two engines started at once on one db share the work; no run is computed twice.
TEST(CampaignCli, TwoEnginesOnOneDbNeverRunTheSameRunTwice) {
  TempDir t("two");
  const std::string study = t.file("two.json"), db = t.file("two.db");
  write_text(study, tiny_study_json("two", 2, 0.80));
  std::vector<std::string> args{"campaign", "run", study, "--db", db, "--jobs", "1", "--checkpoint-s", "0.3"};
  pid_t a = spawn_sinter(args, t.file("a.out"), t.file("a.err"));
  pid_t b = spawn_sinter(args, t.file("b.out"), t.file("b.err"));
  int sa = wait_status(a), sb = wait_status(b);
  EXPECT_TRUE(WIFEXITED(sa) && WEXITSTATUS(sa) == 0) << slurp(t.file("a.err"));
  EXPECT_TRUE(WIFEXITED(sb) && WEXITSTATUS(sb) == 0) << slurp(t.file("b.err"));
  expect_campaign_complete(db, t.path / "two.work", 8);
  Db ro = Db::open(db, OpenMode::read_only);
  // Every task (runs and packings) was started exactly once: claims are exclusive.
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM attempts"), 8 + 4);
  EXPECT_EQ(scalar(ro, "SELECT count(DISTINCT engine_pid) FROM attempts"), 2);

  // The results through query, export and plot.
  auto q = run_sinter({"query", db, "SELECT z0, variant, count(*) FROM runs GROUP BY 1, 2 ORDER BY 1, 2", "--csv"}, t.path);
  ASSERT_EQ(q.exit_code, 0) << q.err;
  EXPECT_EQ(q.out, "z0,variant,count(*)\n4,constant_z8,2\n4,variable_z,2\n5,constant_z8,2\n5,variable_z,2\n");
  auto e = run_sinter({"export", db, "--format", "csv", "--out", t.file("csv")}, t.path);
  ASSERT_EQ(e.exit_code, 0) << e.err;
  auto lines = [](const std::string& p) {
    std::ifstream f(p);
    long n = 0;
    for (std::string l; std::getline(f, l);) ++n;
    return n;
  };
  EXPECT_EQ(lines(t.file("csv/runs.csv")), 1 + 8);
  EXPECT_EQ(lines(t.file("csv/summaries.csv")), 1 + 8);
  EXPECT_EQ(lines(t.file("csv/curves.csv")), 1 + scalar(ro, "SELECT count(*) FROM curves"));
  auto p = run_sinter({"plot", db, "--out", t.file("fig")}, t.path);
  ASSERT_EQ(p.exit_code, 0) << p.err;
  for (const char* f : {"fig/two_density_vs_time.png", "fig/two_mean_z_vs_density.png"}) {
    std::string png = slurp(t.file(f));
    ASSERT_GT(png.size(), 1000u) << f;
    EXPECT_EQ(png.substr(1, 3), "PNG") << f;
  }
  auto v = run_sinter({"campaign", "verify", "--db", db}, t.path);
  EXPECT_EQ(v.exit_code, 0) << v.out << v.err;
  EXPECT_NE(v.out.find("ok"), std::string::npos);
}

namespace {
// Everything a campaign computed, as text, without wall-clock times and process ids.
std::string computed(const std::string& db_path) {
  Db db = Db::open(db_path, OpenMode::read_only);
  std::ostringstream out;
  for (const char* sql :
       {"SELECT run_id, status, time_to_070_s, time_to_075_s, final_density, final_mean_z, "
        "final_time_s, steps, stop_reason, law_evaluations, cg_iterations_total FROM summaries "
        "ORDER BY run_id",
        "SELECT run_id, seq, step, t_s, density, mean_z, box_m, contacts, solver_iterations, "
        "z_histogram FROM curves ORDER BY run_id, seq",
        "SELECT packing_id, status, n_particles, seed FROM packings ORDER BY packing_id"}) {
    auto st = db.prepare(sql);
    while (st.step()) {
      for (int k = 0; k < st.columns(); ++k) out << (st.is_null(k) ? "NULL" : st.text(k)) << '|';
      out << '\n';
    }
  }
  return out.str();
}
}  // namespace

// Issue 14 item 5: two engines started at the same moment on one db and a reader querying all
// the time: each run done exactly once, no "database is locked" reaches anyone, and the db holds
// what a single engine computes.
TEST(CampaignCli, TwoEnginesAndAReaderAtOnceEqualOneEngine) {
  TempDir t("two-equal");
  const std::string study = t.file("eq.json"), db = t.file("eq.db"), single = t.file("single.db");
  write_text(study, tiny_study_json("eq", 2, 0.62, 0.004));
  std::vector<std::string> args{"campaign", "run", study, "--db", db, "--jobs", "1", "--checkpoint-s", "0.3"};
  pid_t a = spawn_sinter(args, t.file("a.out"), t.file("a.err"));
  pid_t b = spawn_sinter(args, t.file("b.out"), t.file("b.err"));
  int sa = 0, sb = 0, reads = 0;
  bool a_done = false, b_done = false;
  std::string reader_errors;
  while (!(a_done && b_done)) {
    a_done = a_done || waitpid(a, &sa, WNOHANG) == a;
    b_done = b_done || waitpid(b, &sb, WNOHANG) == b;
    if (!fs::exists(db)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    auto q = run_sinter({"query", db, "SELECT status, count(*) FROM runs GROUP BY status"}, t.path);
    if (q.exit_code == 0) ++reads;
    else if (q.err.find("empty database") == std::string::npos) reader_errors += q.err;
  }
  EXPECT_TRUE(WIFEXITED(sa) && WEXITSTATUS(sa) == 0) << slurp(t.file("a.err"));
  EXPECT_TRUE(WIFEXITED(sb) && WEXITSTATUS(sb) == 0) << slurp(t.file("b.err"));
  EXPECT_EQ(reader_errors, "");
  EXPECT_GT(reads, 4);
  for (const char* f : {"a.err", "b.err", "a.out", "b.out"})
    EXPECT_EQ(slurp(t.file(f)).find("locked"), std::string::npos) << f << ":\n" << slurp(t.file(f));
  expect_campaign_complete(db, t.path / "eq.work", 8);
  {
    Db ro = Db::open(db, OpenMode::read_only);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM attempts"), 8 + 4);  // each task started once
  }
  auto one = run_sinter({"campaign", "run", study, "--db", single, "--jobs", "2", "--quiet"}, t.path);
  ASSERT_EQ(one.exit_code, 0) << one.err;
  const std::string two_engines = computed(db);
  EXPECT_GT(std::count(two_engines.begin(), two_engines.end(), '\n'), 8 + 4);
  EXPECT_EQ(two_engines, computed(single));
}

// A per-attempt timeout stops the process group (SIGTERM, checkpoint); timeouts are retryable,
// so each retry continues from the checkpoint until the run is done.
TEST(CampaignCli, TimedOutRunsAreRetriedFromTheirCheckpoint) {
  TempDir t("timeout");
  const std::string study = t.file("to.json"), db = t.file("to.db");
  // Steps 5x smaller than the other tests': each run takes several 0.5 s attempts even on a fast,
  // idle machine.
  write_text(study, tiny_study_json("to", 1, 0.88, 0.0002));
  auto r = run_sinter({"campaign", "run", study, "--db", db, "--jobs", "2", "--checkpoint-s", "0.1",
                       "--timeout-s", "0.5", "--max-attempts", "200", "--quiet"}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int resumes = 0;
  expect_campaign_complete(db, t.path / "to.work", 4, &resumes);
  Db ro = Db::open(db, OpenMode::read_only);
  const auto timeouts = scalar(ro, "SELECT count(*) FROM attempts WHERE failure_class = 'timeout'");
  EXPECT_GT(timeouts, 0);
  // Each timed-out attempt that got past its first checkpoint is followed by one resume.
  EXPECT_GT(resumes, 0);
  EXPECT_LE(resumes, timeouts);
}

// Studies share packings by id; a packing file deleted from the work dir is generated again
// instead of failing the runs that need it. Done runs are never redone.
TEST(CampaignCli, SharedPackingIsRegeneratedWhenItsFileIsGone) {
  TempDir t("shared");
  const std::string a = t.file("a.json"), b = t.file("b.json"), db = t.file("s.db");
  write_text(a, tiny_study_json("first", 1, 0.78));
  write_text(b, tiny_study_json("second", 1, 0.79));  // same packings, other stop criterion
  ASSERT_EQ(run_sinter({"campaign", "run", a, "--db", db, "-q"}, t.path).exit_code, 0);
  for (const auto& f : fs::directory_iterator(t.path / "s.work" / "packings"))
    if (f.path().extension() == ".sinp") fs::remove(f.path());
  auto r = run_sinter({"campaign", "run", b, "--db", db}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("generating it again"), std::string::npos) << r.err;
  Db ro = Db::open(db, OpenMode::read_only);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM packings"), 2);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM packings WHERE status = 'done' AND attempts = 2"), 2);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs WHERE status = 'done'"), 8);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs WHERE study = 'first' AND attempts = 1"), 4);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM attempts WHERE outcome = 'done'"), 8 + 4);
}

// `campaign prune`: a missing db is not created; an unknown study is named; forgetting a study
// deletes its unfinished runs (and their checkpoint directories) but keeps the done ones.
TEST(CampaignCli, PruneForgetsAStudyDeletesItsUnfinishedRunsAndKeepsResults) {
  TempDir t("prune");
  const std::string study = t.file("pr.json"), db = t.file("pr.db"), missing = t.file("none.db");
  auto r = run_sinter({"campaign", "prune", "--db", missing}, t.path);
  expect_error_naming(r, missing);
  EXPECT_FALSE(fs::exists(missing));
  // One attempt of 0.3 s each with checkpoints: the runs fail (timeout) and leave checkpoints.
  write_text(study, tiny_study_json("pr", 1, 0.88, 0.0002));
  r = run_sinter({"campaign", "run", study, "--db", db, "--jobs", "2", "--checkpoint-s", "0.05",
                  "--timeout-s", "0.3", "--max-attempts", "1", "--quiet"}, t.path);
  Db ro = Db::open(db, OpenMode::read_only);
  const auto done = scalar(ro, "SELECT count(*) FROM runs WHERE status = 'done'");
  const auto unfinished = scalar(ro, "SELECT count(*) FROM runs WHERE status <> 'done'");
  ASSERT_GT(unfinished, 0) << "every run finished within 0.3 s: nothing to prune";
  const fs::path runs_dir = t.path / "pr.work" / "runs";
  auto run_dirs = [&] {
    std::size_t n = 0;
    for (const auto& e : fs::directory_iterator(runs_dir)) n += e.is_directory();
    return n;
  };
  const std::size_t dirs_before = run_dirs();
  ASSERT_GE(dirs_before, static_cast<std::size_t>(unfinished));
  r = run_sinter({"campaign", "prune", "--db", db, "--study", "nope"}, t.path);
  expect_error_naming(r, db);
  EXPECT_NE(r.err.find("no study named 'nope' (studies: pr)"), std::string::npos) << r.err;
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs"), done + unfinished);
  r = run_sinter({"campaign", "prune", "--db", db, "--study", "pr"}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("deleted " + std::to_string(unfinished) + " unfinished runs"), std::string::npos) << r.out;
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM study"), 0);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM task WHERE kind = 'run'"), done);
  EXPECT_EQ(run_dirs(), dirs_before - static_cast<std::size_t>(unfinished));
  r = run_sinter({"campaign", "verify", "--db", db}, t.path);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

// A setup read from a packing file (issue 12 item 5): its runs go through the campaign like any
// other; once the file changes, `campaign plan` and `campaign run` stop with the file named and
// write nothing, and a packing task whose file changed after planning fails without output.
TEST(CampaignCli, SetupFromAPackingFileRunsAndAChangedFileStopsItBeforeAnythingIsWritten) {
  TempDir t("fromfile");
  const std::string packing = t.file("green.sinp"), study = t.file("s.json"), db = t.file("s.db");
  ASSERT_EQ(run_sinter({"pack", "--n", "150", "--density", "0.556", "--z0", "5", "--seed", "3", "--out", packing, "--quiet"},
                       t.path.parent_path())
                .exit_code,
            0);
  const std::string sha = sha256_hex(slurp(packing));
  std::string doc = tiny_study_json("fromfile", 1, 0.60);
  const auto setups = doc.find("\"setups\"");
  const auto axes = doc.find("\"axes\"");
  doc.replace(setups, axes - setups,
              "\"setups\": {\"g\": {\"file\": \"green.sinp\", \"sha256\": \"" + sha + "\"}},\n  ");
  write_text(study, doc);
  auto r = run_sinter({"campaign", "run", study, "--db", db, "-q"}, t.path.parent_path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  {
    Db ro = Db::open(db, OpenMode::read_only);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs WHERE status = 'done'"), 2);  // the two variants
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM packings WHERE status = 'done' AND n_particles = 150"), 1);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM packings WHERE packing_id = '" + file_packing_identity(sha) + "'"), 1);
  }
  // Another packing written over the file: same name, other bytes.
  ASSERT_EQ(run_sinter({"pack", "--n", "150", "--density", "0.556", "--z0", "5", "--seed", "4", "--out", packing, "--quiet"},
                       t.path.parent_path())
                .exit_code,
            0);
  const auto before = listing(t.path);
  const auto db_bytes = slurp(db);
  for (const auto& cmd : {"plan", "run"}) {
    std::vector<std::string> args{"campaign", cmd, study};
    if (std::string(cmd) == "run") args.insert(args.end(), {"--db", db});
    auto e = run_sinter(args, t.path.parent_path());
    expect_error_naming(e, packing);
    EXPECT_NE(e.err.find("changed since the study was planned"), std::string::npos) << e.err;
  }
  EXPECT_EQ(listing(t.path), before);
  EXPECT_EQ(slurp(db), db_bytes);
  // The packing task itself (the file changed between planning and the task): no output.
  const std::string task = t.file("task.json"), out = t.file("task.sinp");
  write_text(task, "{\"file\": \"" + packing + "\", \"sha256\": \"" + sha + "\", \"n_particles\": 150}");
  auto m = run_sinter({"campaign", "make-packing", "--params", task, "--out", out}, t.path.parent_path());
  expect_error_naming(m, packing);
  EXPECT_NE(m.err.find("changed since the study was planned"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(out));
}
