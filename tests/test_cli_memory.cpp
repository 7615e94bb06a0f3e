// Every `sinter` subcommand, with every option given, parses and fails cleanly under valgrind
// (under ASan itself in the asan preset, where valgrind cannot run the binary): option storage
// must outlive CLI11's parse (a dangling option target once crashed `export`).
#include <cstdlib>

#include "test_campaign_util.hpp"

using namespace sinter::campaign::testing;

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsanBuild = true;
#elif defined(__has_feature)
constexpr bool kAsanBuild = __has_feature(address_sanitizer);
#else
constexpr bool kAsanBuild = false;
#endif

const char* kValgrind = "/usr/bin/valgrind";
constexpr int kMemoryErrorExit = 99;

Result run_checked(const std::vector<std::string>& args, const TempDir& t) {
  std::vector<std::string> all{kValgrind, "-q", "--error-exitcode=" + std::to_string(kMemoryErrorExit),
                               SINTER_BINARY};
  if (kAsanBuild) all = {SINTER_BINARY};  // the binary checks itself; exit code from ASAN_OPTIONS
  all.insert(all.end(), args.begin(), args.end());
  const std::string out = t.file("vg.out"), err = t.file("vg.err");
  int st = wait_status(spawn_program(all, out, err), 300);
  Result r;
  r.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

}  // namespace

TEST(CliMemory, EverySubcommandParsesWithoutMemoryErrors) {
  if (kAsanBuild) {
    // ASan and UBSan exit 1 by default, which is also sinter's exit for bad input. Appended, so
    // that options given from outside (tools/asan.sh's log_path) still hold.
    const std::string code = "exitcode=" + std::to_string(kMemoryErrorExit);
    auto append = [](const char* name, const std::string& more) {
      const char* given = std::getenv(name);
      ::setenv(name, (given && *given ? std::string(given) + ":" + more : more).c_str(), 1);
    };
    append("ASAN_OPTIONS", code + ":abort_on_error=0");
    append("UBSAN_OPTIONS", code + ":halt_on_error=1:abort_on_error=0:print_stacktrace=1");
  } else if (!fs::exists(kValgrind)) {
    GTEST_SKIP() << "valgrind is not installed (tools/install-deps.sh installs it)";
  }
  TempDir t("climem");
  // Files exist (so parsing gets past CLI11's file checks and every option is stored) but are junk.
  const std::string db = t.file("junk.db"), study = t.file("junk.json"), dir = t.file("d");
  write_text(db, "not an SQLite file\n");
  write_text(study, "{ not json\n");
  const std::vector<std::vector<std::string>> commands = {
      {"export", db, "--format", "csv", "--out", dir, "--views", "runs,curves"},
      {"query", db, "SELECT 1", "--csv"},
      {"plot", db, "--out", dir, "--study", "s"},
      {"campaign", "run", study, "--db", db, "--jobs", "1", "--threads-per-run", "1", "--timeout-s", "5",
       "--workdir", dir, "--checkpoint-s", "1", "--max-attempts", "2", "--retry-failed", "-q"},
      {"campaign", "plan", study},
      {"campaign", "status", study, "--db", db},
      {"campaign", "verify", study, "--db", db},
      {"campaign", "prune", "--db", db, "--study", "s"},
      {"campaign", "run-one", "--params", study, "--packing", db, "--dir", dir, "--threads", "1",
       "--checkpoint-s", "1"},
      {"campaign", "make-packing", "--params", study, "--out", dir, "--threads", "1"},
      {"pack", "--n", "10", "--density", "1.5", "--z0", "5", "--distribution", "lognormal",
       "--median-radius-nm", "75", "--sigma-ln", "0.3", "--truncation", "3", "--eta", "1.008",
       "--seed", "2", "--threads", "1", "--attraction-force", "0.001", "--attraction-range", "0.25",
       "--growth-envelope", "0.02", "--max-iterations", "10", "--out", t.file("p.sinp"), "--quiet"},
      {"law", "--z", "4,30", "--s-min", "1.6", "--s-max", "2", "--points", "3"},
      {"simulate", "--packing", db, "--params", study, "--out", t.file("o.csv"), "--checkpoint",
       t.file("c.ckpt"), "--final-configuration", t.file("f.xyz"), "--threads", "1"},
  };
  for (const auto& args : commands) {
    const Result r = run_checked(args, t);
    std::string line;
    for (const auto& a : args) line += a + " ";
    EXPECT_NE(r.exit_code, kMemoryErrorExit) << "memory errors in `sinter " << line << "`:\n" << r.err;
    // Every command above has bad input, so it must fail with a message naming the input file,
    // not succeed or crash.
    EXPECT_TRUE(r.exit_code > 0 && r.exit_code < 128) << "sinter " << line << "exit " << r.exit_code;
    const bool names_input = r.err.find(db) != std::string::npos ||
                             r.err.find(study) != std::string::npos ||
                             (args[0] == "pack" && r.err.find("density") != std::string::npos) ||
                             (args[0] == "law" && r.err.find("Z must be") != std::string::npos);
    EXPECT_TRUE(names_input) << "sinter " << line << ":\n" << r.err;
  }
}
