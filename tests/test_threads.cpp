// Thread count: the solver's results with 1 and 2 threads (the guard against races in its OpenMP
// paths that docs/reliability.md asks for; also what tools/tsan.sh runs under ThreadSanitizer).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "sinter/packing_generator.hpp"
#include "sinter/simulation.hpp"

using namespace sinter;

namespace {

Configuration packing() {
  PackingParams p;
  p.n_particles = 200;
  p.density = 0.6;
  p.target_z = 5;
  p.seed = 3;
  p.threads = 2;
  return generate_packing(p);
}

SimulationParams params(int threads) {
  SimulationParams p;
  p.threads = threads;
  p.stop.density = 0;
  p.stop.steps = 8;
  // Tight CG: the 1- vs 2-thread difference scales with the CG tolerance (measured 4.3e-10 R in
  // positions at 1e-10, 3.5e-12 R at 1e-12); at the default 1e-3 it would hide a small error.
  p.quasi_static.cg_tolerance = 1e-12;
  p.neighbor_skin_fraction = 0.01;  // neighbour-list rebuilds inside the 8 steps
  p.output.every_time_s = 1;
  return p;
}

struct Outcome {
  Configuration end;
  Summary summary;
  std::vector<Sample> samples;
};

Outcome run(const Configuration& c, int threads) {
  Simulation s(c, params(threads));
  s.run({});
  return {s.configuration(), s.summary(), s.samples()};
}

}  // namespace

// Static chunks per thread and sums added in thread order: a given thread count is
// deterministic, so two 2-thread runs must agree bit for bit (a race would show up as a
// difference now and then).
TEST(Threads, TwoThreadRunsAreBitwiseIdentical) {
  const Configuration c = packing();
  const Outcome a = run(c, 2), b = run(c, 2);
  ASSERT_EQ(a.summary.stop_reason, "steps");
  ASSERT_EQ(a.end.size(), b.end.size());
  EXPECT_EQ(0, std::memcmp(a.end.position_m.data(), b.end.position_m.data(), sizeof(Vec3) * a.end.size()));
  EXPECT_EQ(a.end.box_m, b.end.box_m);
  EXPECT_EQ(a.summary.final_time_s, b.summary.final_time_s);
  EXPECT_EQ(a.summary.cg_iterations_total, b.summary.cg_iterations_total);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) {
    EXPECT_EQ(a.samples[k].density, b.samples[k].density);
    EXPECT_EQ(a.samples[k].strain_rate_1_s, b.samples[k].strain_rate_1_s);
  }
}

// 1 and 2 threads split a few sums (law pass totals, the box row of the operator) into chunks,
// so they differ in round-off, which moves CG's last iteration: measured (g++ -O3) 3.5e-12 R in
// positions, 8.9e-16 in the box, 1.1e-14 in time, after 1.3 % shrinkage. The tolerances leave
// 30-100x for other compilers; one stale contact row in one thread's chunk gives 3.8e-3 R.
TEST(Threads, OneAndTwoThreadsAgreeToRoundOff) {
  const Configuration c = packing();
  const Outcome a = run(c, 1), b = run(c, 2);
  ASSERT_EQ(a.summary.stop_reason, "steps");
  ASSERT_EQ(b.summary.stop_reason, "steps");
  ASSERT_GE(a.summary.neighbor_rebuilds, 2);
  ASSERT_EQ(a.end.size(), b.end.size());
  double dx = 0;
  for (std::size_t i = 0; i < a.end.size(); ++i)
    dx = std::max(dx, minimum_image(a.end.position_m[i] - b.end.position_m[i], a.end.box_m).norm() /
                          a.end.radius_m[i]);
  const double moved = c.box_m / a.end.box_m - 1;  // how far the run went: linear shrinkage
  std::printf("shrinkage %.3e, max |dx|/R %.3e, box %.3e, time %.3e, CG %ld vs %ld\n", moved, dx,
              std::abs(a.end.box_m / b.end.box_m - 1), std::abs(a.summary.final_time_s / b.summary.final_time_s - 1),
              a.summary.cg_iterations_total, b.summary.cg_iterations_total);
  EXPECT_GT(moved, 1e-3);
  EXPECT_LT(dx, 1e-10);
  EXPECT_LT(std::abs(a.end.box_m / b.end.box_m - 1), 1e-13);
  EXPECT_LT(std::abs(a.summary.final_time_s / b.summary.final_time_s - 1), 1e-12);
  ASSERT_EQ(a.samples.size(), b.samples.size());
  for (std::size_t k = 0; k < a.samples.size(); ++k) EXPECT_EQ(a.samples[k].contacts, b.samples[k].contacts);
}
