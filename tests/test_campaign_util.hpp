#pragma once
// Helpers of the campaign tests: temporary directories, tiny studies, running `sinter` as a
// child process (as users do), reading the store.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sinter/campaign/store.hpp"
#include "support/temp_dir.hpp"

namespace sinter::campaign::testing {

namespace fs = std::filesystem;

using TempDir = sinter::test::TempDir;

// A small study: 150 particles, stops at density `stop_density`; `runs` = 4 * replicates. Small
// Euler steps and CG tolerance 1e-6 (not the defaults) so that a run lasts long enough for the
// tests to interrupt it.
inline std::string tiny_study_json(const std::string& name, int replicates = 1,
                                   double stop_density = 0.80, double step_strain = 0.001) {
  std::ostringstream s;
  s << R"({"name": ")" << name << R"(", "seed": 11,
  "setups": {"a": {"n_particles": 150, "distribution": "mono", "density": 0.556, "median_radius_nm": 75}},
  "axes": {"z0": [4, 5], "variant": ["variable_z", "constant_z8"]},
  "replicates": )" << replicates << R"(,
  "base": {
    "temperature": {"start_C": 1150, "segments": [{"ramp_K_per_min": 25, "to_C": 1350}, {"hold_s": 0}]},
    "scheme": "quasi_static",
    "quasi_static": {"integrator": "euler", "step_control": "strain", "max_step_strain": )" << step_strain << R"(,
                     "cg_tolerance": 1e-6},
    "stop": {"density": )" << stop_density << R"(, "time_s": 3600, "steps": 5000}}})";
  return s.str();
}

inline void write_text(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
}

inline std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

// Starts the program all[0] (an absolute path) with stdout/stderr to files; returns the pid.
inline pid_t spawn_program(std::vector<std::string> all, const std::string& out,
                           const std::string& err) {
  pid_t pid = fork();
  if (pid == 0) {
    FILE* o = std::freopen(out.c_str(), "w", stdout);
    FILE* e = std::freopen(err.c_str(), "w", stderr);
    (void)o;
    (void)e;
    std::vector<char*> argv;
    for (auto& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return pid;
}

// Starts `sinter args...` with stdout/stderr to files; returns the pid.
inline pid_t spawn_sinter(const std::vector<std::string>& args, const std::string& out,
                          const std::string& err) {
  std::vector<std::string> all{SINTER_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  return spawn_program(std::move(all), out, err);
}

// Waits for `pid` up to `limit_s`; kills it and fails the test if it does not end.
inline int wait_status(pid_t pid, double limit_s = 600) {
  auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    int st = 0;
    pid_t r = waitpid(pid, &st, WNOHANG);
    if (r == pid) return st;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) {
      kill(pid, SIGKILL);
      waitpid(pid, &st, 0);
      ADD_FAILURE() << "process " << pid << " did not finish within " << limit_s << " s";
      return st;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

struct Result {
  int exit_code = -1;
  std::string out, err;
};
inline Result run_sinter(const std::vector<std::string>& args, const fs::path& dir,
                         double limit_s = 600) {
  // The pid keeps two test processes that share `dir` (often /tmp) apart.
  static int n = 0;
  const std::string tag = std::to_string(getpid()) + "-" + std::to_string(++n) + ".txt";
  std::string out = (dir / ("sinter-out-" + tag)).string();
  std::string err = (dir / ("sinter-err-" + tag)).string();
  int st = wait_status(spawn_sinter(args, out, err), limit_s);
  Result r;
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

inline std::int64_t scalar(Db& db, const std::string& sql) {
  auto st = db.prepare(sql);
  EXPECT_TRUE(st.step()) << sql;
  return st.int64(0);
}

// Every file (path and size) under `dir`, to prove that a failing command changed nothing.
inline std::set<std::string> listing(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    s.insert(e.path().string() + ":" +
             (e.is_regular_file() ? std::to_string(e.file_size()) : std::string("dir")));
  return s;
}

// Lines of a run's starts.log by their first word ("fresh", "resume", "finished", ...).
inline std::map<std::string, int> start_events(const fs::path& run_dir) {
  std::map<std::string, int> m;
  std::ifstream f(run_dir / "starts.log");
  for (std::string line; std::getline(f, line);) m[line.substr(0, line.find(' '))]++;
  return m;
}

// The checks every finished campaign must pass: all runs done exactly once, one copy of each
// sample, integrity ok, and each run's solver started from zero exactly once.
inline void expect_campaign_complete(const std::string& db_path, const fs::path& workdir,
                                     long expected_runs, int* resumes = nullptr) {
  Store store(Db::open(db_path, OpenMode::read_only));
  Db& db = store.db();
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs"), expected_runs);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs WHERE status = 'done'"), expected_runs);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM (SELECT task_id FROM attempt a JOIN task t ON "
                       "t.id = a.task_id AND t.kind = 'run' WHERE outcome = 'done' "
                       "GROUP BY task_id HAVING count(*) = 1)"),
            expected_runs);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM curves"),
            scalar(db, "SELECT count(*) FROM (SELECT DISTINCT run_id, step FROM curves)"));
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM summaries"), expected_runs);
  auto problems = store.verify();
  for (const auto& p : problems) ADD_FAILURE() << p;
  auto st = db.prepare("SELECT run_id FROM runs");
  while (st.step()) {
    auto ev = start_events(workdir / "runs" / st.text(0));
    EXPECT_EQ(ev["fresh"], 1) << "run " << st.text(0) << " started from zero " << ev["fresh"] << " times";
    EXPECT_EQ(ev["finished"], 1) << "run " << st.text(0) << " finished " << ev["finished"] << " times";
    if (resumes) *resumes += ev["resume"];
  }
}

}  // namespace sinter::campaign::testing
