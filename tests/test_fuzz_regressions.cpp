// Every input under tests/fuzz/<reader>/ (crashes and hangs the fuzzers found, and the
// issue's own cases) is fed to its reader as the harnesses do (fuzz/readers.hpp): each must
// be read or refused with an InputError naming the input, nothing else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "sinter/campaign/study.hpp"
#define SINTER_FUZZ_DIR SINTER_TEST_DIR "/../fuzz"
#include "../fuzz/readers.hpp"

namespace fs = std::filesystem;

namespace {

void feed_all(const std::string& reader, const std::function<void(const std::string&)>& read) {
  const fs::path dir = fs::path(SINTER_TEST_DIR) / "fuzz" / reader;
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::ifstream in(e.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    ++n;
    try {
      read(ss.str());
    } catch (const sinter::InputError& err) {
      const std::string what = err.what();
      EXPECT_TRUE(what.rfind("fuzz.json: ", 0) == 0 || what.rfind("/dev/shm/sinter-fuzz-", 0) == 0)
          << e.path() << ": the error does not name the input: " << what;
    } catch (const std::exception& err) {
      ADD_FAILURE() << e.path() << ": not an InputError: " << err.what();
    }
  }
  EXPECT_GE(n, 1) << dir;
  std::error_code ec;
  for (const char* ext : {".json", ".sinp", ".ckpt"})
    fs::remove("/dev/shm/sinter-fuzz-" + std::to_string(::getpid()) + ext, ec);
}

}  // namespace

TEST(FuzzRegressions, Study) { feed_all("study", sinter::fuzz::study); }
TEST(FuzzRegressions, Params) { feed_all("params", sinter::fuzz::params); }
TEST(FuzzRegressions, Configuration) { feed_all("configuration", sinter::fuzz::configuration); }
TEST(FuzzRegressions, Checkpoint) { feed_all("checkpoint", sinter::fuzz::checkpoint); }
TEST(FuzzRegressions, Result) { feed_all("result", sinter::fuzz::result); }
