// Depth and size limits of every reader (issue 14 item 1): each limit gives an error naming the
// file and what was exceeded, exits normally (no signal) and leaves the directory as it was.
#include <sys/stat.h>

#include "sinter/binary_io.hpp"
#include "sinter/campaign/study.hpp"
#include "sinter/campaign/worker.hpp"
#include "sinter/configuration.hpp"
#include "sinter/simulation.hpp"
#include "support/errors.hpp"
#include "support/lattices.hpp"
#include "test_campaign_util.hpp"

using namespace sinter;
using namespace sinter::campaign::testing;

namespace {

std::string nested_arrays(int depth) { return std::string(depth, '[') + std::string(depth, ']'); }

// A sparse file of `bytes` (no disk used), to exceed a size limit without writing it.
void sparse_file(const std::string& path, std::uint64_t bytes) {
  std::ofstream(path) << "x";
  ASSERT_EQ(::truncate(path.c_str(), off_t(bytes)), 0) << path;
}

void expect_clean_error(const Result& r, const std::string& path, const std::string& what) {
  EXPECT_EQ(r.exit_code, 2) << r.err;  // an error message, not a signal (139 = SIGSEGV)
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
}

}  // namespace

// The report: 100,000 nested arrays crashed `campaign plan` with a stack overflow.
TEST(InputLimits, DeeplyNestedStudyIsRefusedNotACrash) {
  TempDir t("limits");
  const std::string deep = t.file("deep.json"), object = t.file("object.json");
  write_text(deep, nested_arrays(100000));
  write_text(object, "{\"name\": \"x\", \"axes\": " + nested_arrays(65) + "}");
  const auto before = listing(t.path);
  for (const auto& study : {deep, object}) {
    expect_clean_error(run_sinter({"campaign", "plan", study}, t.path.parent_path()), study,
                       "nested deeper than the limit of 64 levels");
    expect_clean_error(run_sinter({"campaign", "run", study, "--db", t.file("x.db")}, t.path.parent_path()),
                       study, "nested deeper than the limit of 64 levels");
  }
  // Brackets inside strings are text, not nesting; the limit itself is allowed.
  write_text(t.file("strings.json"), "{\"name\": \"" + std::string(1000, '[') + "\"}");
  EXPECT_EQ(test::input_error_of([&] { campaign::load_study(t.file("strings.json")); }).find("nested"),
            std::string::npos);
  write_text(t.file("at_limit.json"), "{\"name\": \"x\", \"axes\": " + nested_arrays(63) + "}");
  const std::string at_limit = test::input_error_of([&] { campaign::load_study(t.file("at_limit.json")); });
  EXPECT_EQ(at_limit.find("nested"), std::string::npos) << at_limit;
  fs::remove(t.file("strings.json"));
  fs::remove(t.file("at_limit.json"));
  EXPECT_EQ(listing(t.path), before);
  EXPECT_FALSE(fs::exists(t.file("x.db")));
}

TEST(InputLimits, StudyWithTooManyCombinationsIsRefusedBeforeExpanding) {
  TempDir t("limits");
  std::string doc = tiny_study_json("huge");
  std::string many = "[";
  for (int k = 0; k < 400; ++k) many += (k ? "," : "") + std::to_string(1000 + k);
  many += "]";
  // 2 x 2 x 400 x 400 = 640,000 runs.
  const auto at = doc.find("\"variant\"");
  doc.insert(at, "\"stop.steps\": " + many + ", \"stop.time_s\": " + many + ", ");
  write_text(t.file("huge.json"), doc);
  const std::string msg = test::input_error_of([&] { campaign::load_study(t.file("huge.json")); });
  EXPECT_NE(msg.find(t.file("huge.json") + ": /axes: expected at most 100000 combinations"),
            std::string::npos) << msg;
}

TEST(InputLimits, ParametersFileDeepOrHugeIsRefused) {
  TempDir t("limits");
  write_configuration(test::sc_lattice(4, 75e-9, 2.0), t.file("sc.sinp"));
  write_text(t.file("deep.json"), "{\"stop\": " + nested_arrays(100000) + "}");
  const auto before = listing(t.path);
  for (const std::string& params : {t.file("deep.json"), std::string("/dev/zero")}) {
    const Result r = run_sinter({"simulate", "--packing", t.file("sc.sinp"), "--params", params,
                                 "--out", t.file("out.csv")},
                                t.path.parent_path());
    expect_clean_error(r, params, params == "/dev/zero" ? "larger than the limit of 16777216 bytes"
                                                        : "nested deeper than the limit");
  }
  EXPECT_EQ(listing(t.path), before);
}

TEST(InputLimits, PackingCountsAndSizesAreRefusedBeforeAllocating) {
  TempDir t("limits");
  // An extended-XYZ header claiming 10^15 particles.
  write_text(t.file("count.xyz"),
             "1000000000000000\nLattice=\"1 0 0 0 1 0 0 0 1\" Properties=pos:R:3:radius:R:1\n0 0 0 0.1\n");
  std::string msg = test::input_error_of([&] { read_configuration(t.file("count.xyz")); });
  EXPECT_NE(msg.find(t.file("count.xyz") + ": line 1: particle count 1000000000000000 exceeds the limit"),
            std::string::npos) << msg;
  write_text(t.file("short.xyz"), "5000\nLattice=\"1 0 0 0 1 0 0 0 1\" Properties=pos:R:3:radius:R:1\n");
  msg = test::input_error_of([&] { read_configuration(t.file("short.xyz")); });
  EXPECT_NE(msg.find("exceeds what the file can hold"), std::string::npos) << msg;
  // A .sinp whose particle count field is 2^60 (checksum valid, so the count is what is checked).
  {
    std::string b = "SINTERPK";
    auto put = [&b](const auto& v) { b.append(reinterpret_cast<const char*>(&v), sizeof v); };
    put(std::uint32_t{1});
    put(std::uint32_t{0});
    put(std::uint64_t{1} << 60);
    b += std::string(64, '\0');
    b += sha256_bytes(b);
    std::ofstream(t.file("count.sinp"), std::ios::binary) << b;
  }
  msg = test::input_error_of([&] { read_configuration(t.file("count.sinp")); });
  EXPECT_NE(msg.find(t.file("count.sinp")), std::string::npos) << msg;
  EXPECT_NE(msg.find("particle count 1152921504606846976 exceeds the file size"), std::string::npos) << msg;
  // Over the size limits: sparse files, refused from their size before any byte is read.
  sparse_file(t.file("big.sinp"), kMaxPackingFileBytes + 1);
  msg = test::input_error_of([&] { read_configuration(t.file("big.sinp")); });
  EXPECT_NE(msg.find(t.file("big.sinp") + ": larger than the limit of " +
                     std::to_string(kMaxPackingFileBytes) + " bytes for a packing file"),
            std::string::npos) << msg;
  sparse_file(t.file("big.ckpt"), kMaxCheckpointBytes + 1);
  msg = test::input_error_of([&] { Simulation::restore(t.file("big.ckpt"), SimulationParams{}); });
  EXPECT_NE(msg.find(t.file("big.ckpt") + ": larger than the limit of " +
                     std::to_string(kMaxCheckpointBytes) + " bytes for a checkpoint"),
            std::string::npos) << msg;
}

TEST(InputLimits, ChildResultFilesDeepOrHugeAreRefused) {
  TempDir t("limits");
  write_text(t.file("deep.json"), "{\"format\": \"sinter-run-result\", \"samples\": " +
                                      nested_arrays(100000) + "}");
  std::string msg = test::input_error_of([&] { campaign::read_result(t.file("deep.json")); });
  EXPECT_NE(msg.find(t.file("deep.json") + ": JSON nested deeper than the limit of 64 levels"),
            std::string::npos) << msg;
  sparse_file(t.file("big.json"), kMaxResultFileBytes + 1);
  msg = test::input_error_of([&] { campaign::read_result(t.file("big.json")); });
  EXPECT_NE(msg.find(t.file("big.json") + ": larger than the limit of " +
                     std::to_string(kMaxResultFileBytes) + " bytes for a run result"),
            std::string::npos) << msg;
}
