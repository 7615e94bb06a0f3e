// The out-of-range evaluations by class (issue 17) in real runs: the six classes add up to the
// run's out-of-range total, a class the law cannot reach stays empty, and a checkpoint carries
// them. Each class on its own is pinned by LawPass/AnyLawKernel.OutOfRangeEvaluationsAreClassified
// (test_quasi_static_blocks).
#include <gtest/gtest.h>

#include <array>

#include "sinter/packing_generator.hpp"
#include "sinter/simulation.hpp"
#include "support/out_of_range_counts.hpp"
#include "support/temp_dir.hpp"

using namespace sinter;

namespace {

// Log-normal sizes: sunk small spheres, so held evaluations too.
Configuration packing() {
  return generate_packing(
      {.n_particles = 300, .density = 0.6, .target_z = 5, .distribution = SizeDistribution::lognormal, .seed = 1});
}

SimulationParams params(double density, ModelVariant variant = ModelVariant::variable_z) {
  SimulationParams p;
  p.threads = 1;
  p.stop.density = density;
  p.model.variant = variant;
  return p;
}

Summary run_to(double density, ModelVariant variant) {
  Simulation s(packing(), params(density, variant));
  s.run({});
  EXPECT_EQ(s.summary().stop_reason, "density");
  // The last sample's cumulative fraction is the summary's (the classes cover the same evaluations).
  EXPECT_EQ(s.samples().back().out_of_range_fraction, s.summary().out_of_range_fraction);
  return s.summary();
}

}  // namespace

TEST(OutOfRangeClasses, AddUpToTheRunsTotal) {
  for (ModelVariant variant : {ModelVariant::variable_z, ModelVariant::constant_z8}) {
    const Summary s = run_to(0.85, variant);
    const OutOfRangeClasses& c = s.out_of_range_classes;
    ASSERT_GT(s.law_evaluations, 0);
    // The fraction is the total over the evaluations: equal doubles, equal totals.
    EXPECT_EQ(static_cast<double>(c.total()) / s.law_evaluations, s.out_of_range_fraction);
    EXPECT_GT(s.out_of_range_fraction, 0.05);  // the run goes well past the tables' ends
    EXPECT_GT(c.held, 0);
    EXPECT_GT(c.below_bcc, 0);
    if (variant == ModelVariant::constant_z8) {
      // Z = 8 reads bcc alone: sc's range cannot count, and psi60's bcc branches are both data
      // across their switch (1.805 to 1.81), so no gap between them can count either.
      EXPECT_EQ(c.below_sc, 0);
      EXPECT_EQ(c.other, 0);
    } else {
      EXPECT_GT(c.below_sc, 0);
    }
  }
}

// Saved mid-run, where every class but `above` has counts: restored as saved, and the run
// continued from the file ends with the counters of the run that went straight through.
TEST(OutOfRangeClasses, SurviveACheckpoint) {
  const sinter::test::TempDir tmp;
  const std::string path = tmp.file("run.ckpt");
  const SimulationParams p = params(0.85);
  Simulation straight(packing(), p);
  straight.run({});
  Simulation first(packing(), p);
  while (first.summary().final_density < 0.78) ASSERT_TRUE(first.step());
  const auto saved = test::total_and_classes(first.summary());
  for (int k : {0, 1, 2, 3, 4, 6}) EXPECT_GT(saved[k], 0) << "class " << k;
  EXPECT_LT(saved[0], test::total_and_classes(straight.summary())[0]);  // more to come after the checkpoint
  first.save_checkpoint(path);
  Simulation resumed = Simulation::restore(path, p);
  EXPECT_EQ(test::total_and_classes(resumed.summary()), saved);
  resumed.run({});
  EXPECT_EQ(test::total_and_classes(resumed.summary()), test::total_and_classes(straight.summary()));
}
