// Resource failures (issue 14 item 4): a full disk or the file size limit stops the engine with
// one clear message, keeps what is done, and the next `sinter campaign run` finishes the
// campaign without --retry-failed.
#include <fcntl.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "sinter/campaign/store.hpp"
#include "sinter/campaign/worker.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign;
using namespace sinter::campaign::testing;

namespace {

// A size-limited tmpfs, mounted for the test and unmounted after it.
struct SmallFs {
  fs::path dir;
  std::string why_not;  // empty when mounted
  SmallFs(const fs::path& d, const char* size) : dir(d) {
    fs::create_directories(dir);
    const std::string opts = std::string("size=") + size + ",mode=0755";
    if (::mount("tmpfs", dir.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, opts.c_str()) != 0)
      why_not = std::strerror(errno);
  }
  ~SmallFs() {
    if (why_not.empty()) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

// Fills the file system of `path` to the last page, then frees `keep` bytes of it again.
void fill_leaving(const std::string& path, off_t keep) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  ASSERT_GE(fd, 0) << path;
  const std::string chunk(1 << 16, 'x');
  off_t size = 0;
  for (;;) {
    const ssize_t w = ::write(fd, chunk.data(), chunk.size());
    if (w <= 0) break;
    size += w;
  }
  ASSERT_EQ(errno, ENOSPC);
  ASSERT_EQ(::ftruncate(fd, size > keep ? size - keep : 0), 0);
  ::close(fd);
}

}  // namespace

// The issue's case: the disk fills while a packing is written. Before: `bad_input`, never
// retried, the packing and its runs stayed failed until --retry-failed.
TEST(Resources, FullDiskStopsTheEngineAndTheNextRunFinishes) {
  TempDir t("resources");
  SmallFs small(t.path / "small", "1m");
  if (!small.why_not.empty())
    GTEST_SKIP() << "cannot mount a tmpfs at " << small.dir << " (" << small.why_not
                 << "): the full-disk case needs root with CAP_SYS_ADMIN";
  const std::string study = t.file("full.json"), db = t.file("full.db");
  const fs::path work = small.dir / "work";
  write_text(study, tiny_study_json("full", 1, 0.60, 0.004));
  fs::create_directories(work / "runs");
  fs::create_directories(work / "packings");
  // Room for the packing's parameters and log (a page each), not for the packing (two pages).
  fill_leaving((small.dir / "filler").string(), 3 * 4096);
  const std::vector<std::string> cmd = {"campaign", "run", study, "--db", db, "--workdir",
                                        work.string(), "--jobs", "1"};
  const Result first = run_sinter(cmd, t.path);
  EXPECT_EQ(first.exit_code, 75) << first.err;
  EXPECT_NE(first.err.find("stopping: packing"), std::string::npos) << first.err;
  EXPECT_NE(first.err.find("No space left on device"), std::string::npos) << first.err;
  EXPECT_NE(first.err.find((work / "packings").string()), std::string::npos) << first.err;
  EXPECT_NE(first.err.find("run the same command again"), std::string::npos) << first.err;
  {
    Store store(Db::open(db, OpenMode::read_only));
    EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM task WHERE status = 'failed'"), 0);
    EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM attempts WHERE failure_class = 'resource'"), 1);
    EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM packings WHERE status = 'interrupted'"), 1);
    EXPECT_EQ(scalar(store.db(), "SELECT count(*) FROM attempts"), 1);  // nothing else started
  }
  fs::remove(small.dir / "filler");  // the space is back
  const Result second = run_sinter(cmd, t.path);
  EXPECT_EQ(second.exit_code, 0) << second.err;
  expect_campaign_complete(db, work, 4);
}

// `ulimit -f`: the write fails with EFBIG (sinter ignores SIGXFSZ) and the child exits with the
// resource code and one line naming the file; nothing is left behind.
TEST(Resources, FileSizeLimitGivesTheResourceExitAndLeavesNoFile) {
  TempDir t("resources");
  write_text(t.file("p.json"), R"({"n_particles": 1000, "density": 0.556, "target_z": 5, "seed": 3})");
  const std::string out = t.file("p.sinp");
  const std::string script = "ulimit -f 8 && exec " + std::string(SINTER_BINARY) +
                             " campaign make-packing --params " + t.file("p.json") + " --out " + out;
  const std::string log = t.file("stderr.txt");
  const int st = wait_status(spawn_program({"/bin/sh", "-c", script}, t.file("stdout.txt"), log));
  const std::string err = slurp(log);
  ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << WTERMSIG(st) << "\n" << err;
  EXPECT_EQ(WEXITSTATUS(st), kExitResource) << err;
  EXPECT_NE(err.find("out of a resource: " + t.path.string()), std::string::npos) << err;
  EXPECT_NE(err.find("File too large"), std::string::npos) << err;
  fs::remove(t.file("p.json"));
  fs::remove(t.file("stdout.txt"));
  fs::remove(log);
  EXPECT_TRUE(fs::is_empty(t.path)) << "left behind: " << fs::directory_iterator(t.path)->path();
}

// Too many open files (RLIMIT_NOFILE 4: stdin, stdout and stderr leave one descriptor): the child
// exits with the resource code and names the file it could not open, with nothing of the run
// written; the same command without the limit then finishes the run.
TEST(Resources, TooManyOpenFilesGivesTheResourceExit) {
  TempDir t("resources");
  write_text(t.file("p.json"), R"({"n_particles": 100, "density": 0.556, "target_z": 5, "seed": 3})");
  const std::string packing = t.file("p.sinp");
  ASSERT_EQ(run_sinter({"campaign", "make-packing", "--params", t.file("p.json"), "--out", packing}, t.path).exit_code, 0);
  write_text(t.file("r.json"), R"({"stop": {"steps": 3}})");
  const fs::path dir = t.path / "run";
  std::vector<std::string> args{SINTER_BINARY, "campaign", "run-one", "--params", t.file("r.json"), "--packing",
                                packing, "--dir", dir.string(), "--threads", "1"};
  const std::string log = t.file("stderr.txt");
  const std::string suppressions = t.file("ubsan.supp");
  write_text(suppressions, "vptr:*\n");
  const pid_t pid = fork();
  if (pid == 0) {
    // Exactly stdin, stdout and stderr open, whatever the test process holds.
    if (!std::freopen("/dev/null", "r", stdin) || !std::freopen(t.file("stdout.txt").c_str(), "w", stdout) ||
        !std::freopen(log.c_str(), "w", stderr))
      _exit(126);
    ::close_range(3, ~0U, 0);
    // In an ASan + UBSan build the sanitizers' own checks need descriptors: LeakSanitizer's at
    // exit, and UBSan's vptr check, which tests that memory is readable through a pipe(2) and,
    // when the pipe cannot be made, reports every polymorphic object as having an invalid vptr
    // (first in CLI11's App constructor). Both are off for this child only (a suppression of
    // every vptr report); the same command runs with every check below, without the limit.
    const auto append = [](const char* name, const std::string& option) {
      const char* given = std::getenv(name);
      ::setenv(name, (given && *given ? std::string(given) + ":" : std::string()).append(option).c_str(), 1);
    };
    append("ASAN_OPTIONS", "detect_leaks=0");
    append("UBSAN_OPTIONS", "suppressions=" + suppressions);
    const rlimit four{4, 4};
    if (::setrlimit(RLIMIT_NOFILE, &four) != 0) _exit(125);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  const int st = wait_status(pid);
  const std::string err = slurp(log);
  ASSERT_TRUE(WIFEXITED(st)) << "killed by signal " << WTERMSIG(st) << "\n" << err;
  EXPECT_EQ(WEXITSTATUS(st), kExitResource) << err;
  EXPECT_NE(err.find("out of a resource: " + t.path.string()), std::string::npos) << err;
  EXPECT_NE(err.find("Too many open files"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(dir / "checkpoint"));
  EXPECT_FALSE(fs::exists(dir / "result.json"));
  args.erase(args.begin());
  const Result again = run_sinter(args, t.path);
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(fs::exists(dir / "result.json"));
}
