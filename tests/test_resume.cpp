// Resume after kill -9 of the engine at random moments, after SIGINT, and of one run's child.
#include <fmt/format.h>

#include <random>

#include "sinter/campaign/store.hpp"

#include "test_campaign_util.hpp"

using namespace sinter::campaign;
using namespace sinter::campaign::testing;

namespace {

std::vector<std::string> run_args(const std::string& study, const std::string& db,
                                  const std::vector<std::string>& extra = {}) {
  std::vector<std::string> a{"campaign", "run", study, "--db", db, "--jobs", "2",
                             "--checkpoint-s", "0.2"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

bool exited_by_itself(pid_t pid, int& status) { return waitpid(pid, &status, WNOHANG) == pid; }

// Every sample's physics columns, in order (wall_s differs between processes by nature).
std::vector<std::string> curve_rows(const std::string& db_path) {
  Db db = Db::open(db_path, OpenMode::read_only);
  auto st = db.prepare("SELECT run_id, seq, step, t_s, density, mean_z, contacts, neck_ratio_mean "
                       "FROM curves ORDER BY run_id, seq");
  std::vector<std::string> rows;
  while (st.step()) {
    std::string r;
    // Doubles in shortest round-trip form: equal strings mean bitwise-equal values.
    for (int c = 0; c < st.columns(); ++c)
      r += (c ? "|" : "") + (st.type(c) == SQLITE_FLOAT ? fmt::format("{}", st.real(c)) : st.text(c));
    rows.push_back(r);
  }
  return rows;
}

}  // namespace

// kill -9 of the engine at >= 10 random moments (seeded), each followed by a resume: every run
// ends done exactly once, its solver started from zero once, no duplicate samples, integrity ok.
TEST(Resume, EngineKilledAtTenRandomMomentsThenResumed) {
  TempDir t("resume");
  const long runs = 8;  // 2 replicates x Z0 {4,5} x both variants, 4 packings
  // The same campaign without interruptions: resumed runs must reproduce it exactly (threads = 1
  // and restores are exact, so the comparison is bitwise).
  const std::string ref_study = t.file("kill.json"), ref_db = t.file("reference.db");
  write_text(ref_study, tiny_study_json("kill", 2, 0.82));
  const auto ref_start = std::chrono::steady_clock::now();
  auto ref = run_sinter(run_args(ref_study, ref_db, {"--quiet"}), t.path);
  ASSERT_EQ(ref.exit_code, 0) << ref.err;
  // Kill moments as fractions of the uninterrupted campaign's wall time, so that they fall
  // inside it on a fast machine and after the first checkpoints on a slow one (a sanitizer
  // build, a loaded machine).
  const double ref_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - ref_start).count();
  std::mt19937 rng(20261214);
  std::uniform_real_distribution<double> delay_s(0.02 * ref_s, 0.6 * ref_s);
  const auto reference = curve_rows(ref_db);
  int kills = 0, rounds = 0, resumes = 0;
  // On a loaded machine the first kills may all land before any run's first checkpoint: then
  // more rounds (up to 6) until a resume from a checkpoint has been seen.
  while (kills < 10 || (resumes == 0 && rounds < 6)) {
    // A round is one campaign on a fresh db, killed until it completes on its own (or, once it
    // reached its kill cap, finished without kills).
    const int kill_cap = kills < 10 ? 10 : kills + 10;
    const fs::path dir = t.path / ("round" + std::to_string(++rounds));
    fs::create_directories(dir);
    const std::string study = (dir / "kill.json").string(), db = (dir / "kill.db").string();
    write_text(study, tiny_study_json("kill", 2, 0.82));
    for (;;) {
      pid_t engine = spawn_sinter(run_args(study, db, {"--quiet"}), (dir / "out.txt").string(),
                                  (dir / "err.txt").string());
      auto until = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(delay_s(rng)));
      int status = 0;
      bool ended = false;
      while (std::chrono::steady_clock::now() < until)
        if ((ended = exited_by_itself(engine, status))) break;
        else std::this_thread::sleep_for(std::chrono::milliseconds(5));
      if (ended) {
        ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp((dir / "err.txt").string());
        break;  // this round's campaign completed
      }
      kill(engine, SIGKILL);
      waitpid(engine, &status, 0);
      ++kills;
      if (kills >= kill_cap) {
        // Finish this round without further kills.
        auto r = run_sinter(run_args(study, db, {"--quiet"}), dir);
        ASSERT_EQ(r.exit_code, 0) << r.err;
        break;
      }
    }
    expect_campaign_complete(db, dir / "kill.work", runs, &resumes);
    EXPECT_EQ(curve_rows(db), reference) << "round " << rounds << ": curves differ from the uninterrupted campaign";
    // Running the finished campaign again starts no process.
    auto again = run_sinter(run_args(study, db), dir);
    EXPECT_EQ(again.exit_code, 0) << again.err;
    EXPECT_NE(again.err.find("0 processes started"), std::string::npos) << again.err;
  }
  std::printf("%d kills over %d rounds; %d resumes from checkpoints; uninterrupted campaign %.2f s\n", kills,
              rounds, resumes, ref_s);
  EXPECT_GE(kills, 10);
  // The kills hit running solvers, which continued from their checkpoints (not from zero).
  EXPECT_GT(resumes, 0);
}

// SIGINT: children checkpoint, runs are marked interrupted, the engine exits 130; the same
// command continues them from their checkpoints.
TEST(Resume, InterruptCheckpointsAndTheSameCommandContinues) {
  TempDir t("sigint");
  const std::string study = t.file("int.json"), db = t.file("int.db");
  write_text(study, tiny_study_json("int", 1, 0.84));
  pid_t engine = spawn_sinter(run_args(study, db), t.file("out.txt"), t.file("err.txt"));
  // Interrupt once some run has made progress.
  for (int k = 0; k < 3000; ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    bool progress = false;
    if (fs::exists(t.path / "int.work" / "runs"))
      for (const auto& d : fs::directory_iterator(t.path / "int.work" / "runs"))
        progress = progress || fs::exists(d.path() / "progress.json");
    if (progress) break;
  }
  kill(engine, SIGINT);
  int st = wait_status(engine, 120);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 130) << slurp(t.file("err.txt"));
  {
    Db ro = Db::open(db, OpenMode::read_only);
    EXPECT_GE(scalar(ro, "SELECT count(*) FROM runs WHERE status = 'interrupted'"), 1);
    EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs WHERE status = 'running'"), 0);
  }
  auto r = run_sinter(run_args(study, db), t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  int resumes = 0;
  expect_campaign_complete(db, t.path / "int.work", 4, &resumes);
  EXPECT_GE(resumes, 1);
}

// kill -9 of one run's child: only that run is affected (a retryable "signal" failure); it is
// retried in the same session from its checkpoint; the other runs ran once.
TEST(Resume, KilledChildOnlyAffectsItsRunWhichResumes) {
  TempDir t("child");
  const std::string study = t.file("child.json"), db = t.file("child.db");
  write_text(study, tiny_study_json("child", 1, 0.84, 0.0002));  // long enough to kill mid-run
  pid_t engine = spawn_sinter(run_args(study, db), t.file("out.txt"), t.file("err.txt"));
  std::string victim;
  int child = 0;
  for (int k = 0; k < 3000 && victim.empty(); ++k) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!fs::exists(db)) continue;
    try {
      Db ro = Db::open(db, OpenMode::read_only);
      auto st = ro.prepare("SELECT id, child_pid FROM task WHERE kind = 'run' AND status = "
                           "'running' AND child_pid IS NOT NULL");
      while (st.step() && victim.empty()) {
        // Wait until the run has checkpointed at least once after its start.
        auto dir = t.path / "child.work" / "runs" / st.text(0);
        if (fs::exists(dir / "progress.json") && start_events(dir)["fresh"] == 1) {
          victim = st.text(0);
          child = static_cast<int>(st.int64(1));
        }
      }
    } catch (const sinter::InputError&) {
      // The db is being created.
    }
  }
  ASSERT_FALSE(victim.empty()) << "no run was seen running";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // past a checkpoint (0.2 s)
  ASSERT_EQ(kill(child, SIGKILL), 0);
  int st = wait_status(engine, 300);
  ASSERT_TRUE(WIFEXITED(st));
  EXPECT_EQ(WEXITSTATUS(st), 0) << slurp(t.file("err.txt"));
  int resumes = 0;
  expect_campaign_complete(db, t.path / "child.work", 4, &resumes);
  Db ro = Db::open(db, OpenMode::read_only);
  EXPECT_EQ(scalar(ro, "SELECT attempts FROM runs WHERE run_id = '" + victim + "'"), 2);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM attempts WHERE id = '" + victim +
                           "' AND failure_class = 'signal' AND term_signal = 9"), 1);
  EXPECT_EQ(scalar(ro, "SELECT count(*) FROM runs WHERE run_id <> '" + victim + "' AND attempts = 1"), 3);
  EXPECT_EQ(start_events(t.path / "child.work" / "runs" / victim)["resume"], 1);
}
