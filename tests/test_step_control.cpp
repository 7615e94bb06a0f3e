// Error-controlled Heun steps (QuasiStaticOptions::step_control = error): accuracy against a
// run at a 10x tighter tolerance on a loose log-normal packing whose contacts form and break,
// rejected steps redone, and the options that cannot work together refused.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sinter/packing_generator.hpp"
#include "sinter/simulation.hpp"
#include "support/lattices.hpp"

using namespace sinter;

namespace {

// Log-normal at density 0.565, Z0 = 4 (setup 2's kind).
Configuration loose_lognormal(int n = 400, unsigned seed = 11) {
  PackingParams pp;
  pp.n_particles = n;
  pp.density = 0.565;
  pp.target_z = 4;
  pp.distribution = SizeDistribution::lognormal;
  pp.seed = seed;
  return generate_packing(pp);
}

SimulationParams params(double error_tolerance) {
  SimulationParams p;
  p.quasi_static.error_tolerance = error_tolerance;
  p.quasi_static.cg_tolerance = 1e-8;  // the step's error, not the solver's
  p.stop.density = 0.76;
  p.output.every_density = 0.002;
  return p;
}

// Density at time t on the sampled curve (linear between samples).
double density_at(const std::vector<Sample>& s, double t) {
  auto it = std::lower_bound(s.begin(), s.end(), t, [](const Sample& a, double v) { return a.t_s < v; });
  if (it == s.begin()) return it->density;
  const Sample &b = *it, &a = *(it - 1);
  return a.density + (b.density - a.density) * (t - a.t_s) / (b.t_s - a.t_s);
}

}  // namespace

// On a packing of 400 the error is set mostly by the order of its contact events, not by the
// step: over seeds 11-18 the largest density error of one run spans 0.7e-4 to 7e-4 (1.1e-4 to
// 1.7e-3 before model version 7's rotational drag), and under a change of the rotational drag
// alone one packing's error moves between 1e-4 and 3e-4 (results/drag/README.md). One packing is
// therefore a coin toss against the 3e-4 floor; the median over eight is the claim tested.
TEST(StepControl, DefaultToleranceTracksTightReferenceThroughContactEvents) {
  std::vector<double> drho, dt75;
  for (unsigned seed = 11; seed <= 18; ++seed) {
    const Configuration c = loose_lognormal(400, seed);
    Simulation ref(c, params(0.1 * QuasiStaticOptions{}.error_tolerance));
    ref.run({});
    Simulation run(c, params(QuasiStaticOptions{}.error_tolerance));
    run.run({});
    ASSERT_EQ(ref.summary().stop_reason, "density") << seed << ": " << ref.summary().failure_message;
    ASSERT_EQ(run.summary().stop_reason, "density") << seed << ": " << run.summary().failure_message;
    long formed = 0;
    for (const Sample& s : run.samples()) formed += s.contacts_formed;
    ASSERT_GT(formed, 100) << seed;  // the window has contact events (births), not only smooth flow
    double worst = 0;
    for (const Sample& s : run.samples())
      if (s.t_s <= ref.samples().back().t_s) worst = std::max(worst, std::abs(s.density - density_at(ref.samples(), s.t_s)));
    const double t75 = run.summary().time_to_density_s[1], t75_ref = ref.summary().time_to_density_s[1];
    drho.push_back(worst);
    dt75.push_back(std::abs(t75 / t75_ref - 1));
    EXPECT_LT(run.summary().steps, ref.summary().steps / 3) << seed;  // the tolerance buys steps
    std::printf("seed %u: %ld steps (%ld rejected), reference %ld steps; max |drho| %.2e, t_0.75 %.2e\n", seed,
                run.summary().steps, run.summary().rejected_steps, ref.summary().steps, worst, dt75.back());
  }
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
  };
  // Issue 11's accuracy floor for the default tolerance: 3e-4 in density and 3e-4 relative in
  // the time to 0.75, here for the median packing.
  EXPECT_LE(median(drho), 3e-4);
  EXPECT_LE(median(dt75), 3e-4);
}

// Early sampling (OutputOptions::early_every_density): inside the window a sample every 1e-4
// in density and no step longer than that, so the start of the curve is resolved.
TEST(StepControl, EarlySamplingResolvesTheStart) {
  const Configuration c = loose_lognormal();
  SimulationParams p = params(QuasiStaticOptions{}.error_tolerance);
  p.stop.density = 0.59;
  Simulation plain(c, p);
  plain.run({});
  p.output.early_every_density = 1e-4;
  p.output.early_window_density = 0.01;
  Simulation early(c, p);
  early.run({});
  ASSERT_EQ(early.summary().stop_reason, "density") << early.summary().failure_message;
  const std::vector<Sample>& s = early.samples();
  const double rho0 = s.front().density;
  int in_window = 0;
  for (std::size_t k = 1; k < s.size() && s[k].density < rho0 + 0.01; ++k) {
    ++in_window;
    // A sample is taken once the density rose by 1e-4, by a step of at most 1.5e-4 (longer
    // ones are redone): two samples are at most 2.5e-4 apart.
    EXPECT_LE(s[k].density - s[k - 1].density, 2.5e-4 * (1 + 1e-9)) << "sample " << k;
  }
  EXPECT_GE(in_window, 80);  // ~100 intervals of 1e-4 in a window of 0.01
  int plain_in_window = 0;
  for (const Sample& q : plain.samples()) plain_in_window += q.density < rho0 + 0.01;
  EXPECT_LT(plain_in_window, in_window / 4);
  // Shorter steps only: the curve stays within the default tolerance's accuracy (3e-4).
  double worst = 0;
  for (const Sample& q : plain.samples())
    if (q.t_s <= s.back().t_s) worst = std::max(worst, std::abs(q.density - density_at(s, q.t_s)));
  EXPECT_LE(worst, 3e-4);
}

TEST(StepControl, RejectedStepsAreRedoneAndCounted) {
  // The first trial step is the displacement estimate at max_step_strain 8e-3; at tolerance 1e-6
  // it is far too large and must be redone smaller.
  const Configuration c = loose_lognormal();
  SimulationParams p = params(1e-6);
  p.stop.density = 0;
  p.stop.steps = 5;
  Simulation sim(c, p);
  sim.run({});
  ASSERT_EQ(sim.summary().stop_reason, "steps") << sim.summary().failure_message;
  EXPECT_GE(sim.summary().rejected_steps, 1);
  // Per step one solve at its start and one per trial; one more at the start of the stopping step.
  EXPECT_EQ(sim.summary().solves, 2 * sim.summary().steps + sim.summary().rejected_steps + 1);
}

TEST(StepControl, EulerCannotEstimateItsError) {
  SimulationParams p;
  p.quasi_static.integrator = Integrator::euler;  // step_control stays error
  EXPECT_THROW(Simulation(loose_lognormal(), p), InputError);
  p.quasi_static.step_control = StepControl::strain;
  EXPECT_NO_THROW(Simulation(loose_lognormal(), p));
}

// start_rates: predicted. The start rates of a step are the last step's predictor rates: one
// solve per trial instead of two per step, and the curve tracks the 10x tighter reference within
// the default's stated accuracy (3e-4 in density and relative in the time to 0.75). A
// checkpoint taken mid-run resumes to the same bytes.
TEST(StepControl, PredictedStartRatesSolveOncePerTrialWithinTheStatedAccuracy) {
  const Configuration c = loose_lognormal();
  Simulation ref(c, params(0.1 * QuasiStaticOptions{}.error_tolerance));
  ref.run({});
  SimulationParams p = params(QuasiStaticOptions{}.error_tolerance);
  p.quasi_static.start_rates = StartRates::predicted;
  Simulation run(c, p);
  run.run({});
  ASSERT_EQ(run.summary().stop_reason, "density") << run.summary().failure_message;
  // One solve at the first start, then one per trial (accepted or rejected).
  EXPECT_EQ(run.summary().solves, 1 + run.summary().steps + run.summary().rejected_steps);
  double worst = 0;
  for (const Sample& s : run.samples())
    if (s.t_s <= ref.samples().back().t_s) worst = std::max(worst, std::abs(s.density - density_at(ref.samples(), s.t_s)));
  EXPECT_LE(worst, 3e-4);
  const double t75 = run.summary().time_to_density_s[1], t75_ref = ref.summary().time_to_density_s[1];
  EXPECT_LE(std::abs(t75 / t75_ref - 1), 3e-4);

  const std::string ck = ::testing::TempDir() + "/predicted_start_rates_" + std::to_string(::getpid()) + ".ckpt";
  Simulation first(c, p);
  for (int k = 0; k < 7 && first.step(); ++k) {
  }
  first.save_checkpoint(ck);
  Simulation resumed = Simulation::restore(ck, p);
  resumed.run({});
  std::remove(ck.c_str());
  ASSERT_EQ(resumed.samples().size(), run.samples().size());
  for (std::size_t k = 0; k < run.samples().size(); ++k) {
    EXPECT_EQ(resumed.samples()[k].t_s, run.samples()[k].t_s) << "sample " << k;
    EXPECT_EQ(resumed.samples()[k].density, run.samples()[k].density) << "sample " << k;
  }
}

TEST(StepControl, PredictedStartRatesNeedErrorControl) {
  SimulationParams p = params(QuasiStaticOptions{}.error_tolerance);
  p.quasi_static.start_rates = StartRates::predicted;
  p.quasi_static.step_control = StepControl::strain;
  try {
    Simulation sim(loose_lognormal(), p);
    FAIL() << "predicted start rates accepted with strain step control";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("quasi_static.start_rates"), std::string::npos) << e.what();
  }
}

// error_contacts: pairs sunk below the law's hold point (s < 1.5, the law held there) are left
// out of the error estimate by default (not_held) and counted with `all`. A 3,000-particle
// log-normal Z0 = 4 packing (results/step-control/) at constant Z = 8 until density 0.90: in its
// last quarter (density 0.68 to 0.90) such pairs sit near coincident centres, where the force's
// direction flips, and with `all` they set the step (docs/benchmarks.md section 23: 339 against
// 165 steps; here 333 against 183).
TEST(StepControl, PairsBelowTheHoldPointAreLeftOutOfTheErrorByDefault) {
  const Configuration c = loose_lognormal(3000, 1);
  auto run = [&](ErrorContacts e) {
    SimulationParams p;
    p.model.variant = ModelVariant::constant_z8;
    p.quasi_static.error_contacts = e;
    p.stop.density = 0.90;
    p.output.every_density = 0.01;
    Simulation sim(c, p);
    sim.run({});
    EXPECT_EQ(sim.summary().stop_reason, "density") << sim.summary().failure_message;
    return sim.summary();
  };
  EXPECT_EQ(SimulationParams{}.quasi_static.error_contacts, ErrorContacts::not_held);
  const auto not_held = run(ErrorContacts::not_held), all = run(ErrorContacts::all);
  std::printf("steps to density 0.90: not_held %ld, all %ld; t_0.85 %.2f s, %.2f s\n", not_held.steps, all.steps,
              not_held.time_to_density_s[3], all.time_to_density_s[3]);
  EXPECT_LT(3 * not_held.steps, 2 * all.steps);
  // The time to 0.85 moves by less than the seed-to-seed spread (3-5e-3, results/paper/).
  EXPECT_NEAR(not_held.time_to_density_s[3] / all.time_to_density_s[3], 1, 1e-3);
}
