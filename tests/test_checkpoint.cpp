// Checkpoints: round trip, bitwise-identical continuation (same thread count), and refusal of
// corrupt, truncated or mismatched files with a clear error.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "sinter/binary_io.hpp"
#include "sinter/simulation.hpp"
#include "support/out_of_range_counts.hpp"
#include "support/lattices.hpp"
#include "support/temp_dir.hpp"

using namespace sinter;

namespace {

Configuration jittered_sc(unsigned seed) { return test::jittered_sc_lattice(6, 75e-9, 1.99, 0.004, seed); }

SimulationParams params() {
  SimulationParams p;
  p.quasi_static.step_control = StepControl::strain;  // 120 short steps
  p.quasi_static.max_dT_per_step_K = 2;
  p.threads = 2;
  p.stop.density = 0.0;
  p.stop.steps = 120;
  p.neighbor_skin_fraction = 0.01;  // small skin: several rebuilds and a spatial sort in the run
  p.sort_every_rebuilds = 2;
  p.output.every_time_s = 5;
  return p;
}

void expect_same_state(const Simulation& a, const Simulation& b) {
  const Configuration ca = a.configuration(), cb = b.configuration();
  ASSERT_EQ(ca.size(), cb.size());
  EXPECT_EQ(0, std::memcmp(ca.position_m.data(), cb.position_m.data(), sizeof(Vec3) * ca.size()));  // bitwise
  EXPECT_EQ(ca.box_m, cb.box_m);
  EXPECT_EQ(a.summary().final_time_s, b.summary().final_time_s);
  ASSERT_EQ(a.samples().size(), b.samples().size());
  for (std::size_t k = 0; k < a.samples().size(); ++k) {
    EXPECT_EQ(a.samples()[k].t_s, b.samples()[k].t_s);
    EXPECT_EQ(a.samples()[k].density, b.samples()[k].density);
    EXPECT_EQ(a.samples()[k].contacts_formed, b.samples()[k].contacts_formed);
  }
}

}  // namespace

// Error control takes steps ~10x longer than the strain step of params(): 40 of them reach
// density ~0.84 (120 would run far past the tables), with the checkpoint at step 20.
SimulationParams error_control_params() {
  SimulationParams p = params();
  p.quasi_static.step_control = StepControl::error;
  p.stop.steps = 40;
  return p;
}

void check_bitwise_continuation(const SimulationParams& p, const std::string& path, int checkpoint_step) {
  const Configuration c = jittered_sc(1);
  Simulation straight(c, p);
  straight.run({});
  ASSERT_EQ(straight.summary().stop_reason, "steps");
  ASSERT_GE(straight.neighbor_rebuilds(), 3);  // the state crosses rebuilds and sorts

  Simulation first(c, p);
  for (int k = 0; k < checkpoint_step; ++k) first.step();
  first.save_checkpoint(path);
  Simulation resumed = Simulation::restore(path, p);
  EXPECT_EQ(test::total_and_classes(resumed.summary()), test::total_and_classes(first.summary()));  // restored as saved
  resumed.run({});
  expect_same_state(straight, resumed);
  EXPECT_EQ(straight.summary().cg_iterations_total, resumed.summary().cg_iterations_total);
  EXPECT_EQ(test::total_and_classes(straight.summary()), test::total_and_classes(resumed.summary()));
  EXPECT_EQ(straight.summary().out_of_range_fraction, resumed.summary().out_of_range_fraction);
  EXPECT_EQ(straight.summary().factorizations, resumed.summary().factorizations);
  // The interrupted object itself continues identically too (saving has no side effects).
  first.run({});
  expect_same_state(straight, first);
}

TEST(Checkpoint, ContinuationIsBitwiseIdentical) {
  const sinter::test::TempDir tmp;
  check_bitwise_continuation(params(), tmp.file("run.ckpt"), 55);
}

TEST(Checkpoint, ContinuationWithErrorControlIsBitwiseIdentical) {
  const sinter::test::TempDir tmp;
  check_bitwise_continuation(error_control_params(), tmp.file("run_error.ckpt"), 20);
}

// The Cholesky preconditioner's factor is not saved: the restored run makes it again from the
// state it was made at, so the CG iterates (and everything after) are the same bit for bit.
TEST(Checkpoint, ContinuationWithCholeskyIsBitwiseIdentical) {
  SimulationParams p = error_control_params();
  p.quasi_static.preconditioner = Preconditioner::cholesky;
  const sinter::test::TempDir tmp;
  check_bitwise_continuation(p, tmp.file("run_cholesky.ckpt"), 20);
}

TEST(Checkpoint, CorruptTruncatedAndMismatchedAreRefused) {
  const sinter::test::TempDir tmp;
  const std::string path = tmp.file("ok.ckpt");
  Simulation sim(jittered_sc(2), params());
  for (int k = 0; k < 5; ++k) sim.step();
  sim.save_checkpoint(path);
  const std::string bytes = read_file_bytes(path);
  auto expect_refused = [&](const std::string& content, const SimulationParams& p, const char* needle) {
    const std::string bad = tmp.file("bad.ckpt");
    std::ofstream(bad, std::ios::binary) << content;
    try {
      Simulation::restore(bad, p);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.ckpt"), std::string::npos) << e.what();
    }
  };
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x10;
  expect_refused(flipped, params(), "checksum");
  expect_refused(bytes.substr(0, bytes.size() / 3), params(), "checksum");
  expect_refused(bytes.substr(0, 10), params(), "truncated");
  SimulationParams other = params();
  other.material.surface_energy_J_m2 *= 2;
  expect_refused(bytes, other, "different parameters");
  // A checkpoint of version 2 (before the out-of-range classes), its checksum intact: refused by
  // its version (a campaign then starts the run over), not read with counters it lacks.
  std::string v2 = bytes.substr(0, bytes.size() - 32);
  const std::uint32_t two = 2;
  std::memcpy(&v2[sizeof(std::uint64_t)], &two, sizeof two);
  expect_refused(v2 + sha256_bytes(v2), params(), "checkpoint version 2, this build reads");
  EXPECT_THROW(Simulation::restore(tmp.file("missing.ckpt"), params()), InputError);
  // Other threads and stop criteria are allowed on restore.
  SimulationParams more = params();
  more.threads = 1;
  more.stop.steps = 10;
  EXPECT_NO_THROW(Simulation::restore(path, more));
}
