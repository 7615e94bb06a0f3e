// Where each scheme fails and how it says so (issue 5, item 4; the campaign version is
// studies/stability.json): on 200-particle generated packings every case ends with its failure
// class or finishes, never crashes, and no sample holds a non-finite value.
#include <gtest/gtest.h>

#include <cmath>

#include "sinter/packing_generator.hpp"
#include "sinter/simulation.hpp"
#include "support/explicit_limit.hpp"

using namespace sinter;

namespace {

constexpr double kR = 75e-9;

// Mono-sized (the explicit limit helper needs equal radii), density 0.556, Z0 = 5.
const Configuration& packing() {
  static const Configuration c = [] {
    PackingParams pp;
    pp.n_particles = 200;
    pp.density = 0.556;
    pp.target_z = 5;
    pp.median_radius_m = kR;
    pp.seed = 5;
    return generate_packing(pp);
  }();
  return c;
}

// The same packing with particle 0 shrunk to 70 %: it loses its contacts (a rattler).
Configuration with_rattler() {
  Configuration c = packing();
  c.radius_m[0] *= 0.7;
  return c;
}

SimulationParams isothermal() {
  SimulationParams p;
  p.temperature.start_K = 1350 + 273.15;
  p.temperature.segments.clear();
  p.stop.density = 0.70;
  p.stop.steps = 3000;
  p.output.every_density = 0.005;
  return p;
}

Summary run(const Configuration& c, const SimulationParams& p) {
  Simulation sim(c, p);
  sim.run({});
  for (const Sample& s : sim.samples())
    for (double v : {s.t_s, s.density, s.mean_z, s.box_m, s.strain_rate_1_s, s.neck_ratio_mean, s.solver_residual,
                     s.inertia_ratio})
      EXPECT_TRUE(std::isfinite(v)) << "step " << s.step;
  const Summary sm = sim.summary();
  EXPECT_TRUE(std::isfinite(sm.final_density) && std::isfinite(sm.final_time_s));
  std::printf("  -> %s (%s) after %ld steps, density %.4f: %s\n", to_string(sm.failure).c_str(),
              sm.stop_reason.c_str(), sm.steps, sm.final_density, sm.failure_message.c_str());
  return sm;
}

}  // namespace

TEST(Stability, ExplicitStepsAroundTwoOverLambdaMax) {
  SimulationParams p = isothermal();
  p.scheme = "explicit";
  p.explicit_scheme.mass_scaling = MassScaling::density;
  p.explicit_scheme.mass_scale = 1e17;  // steps short against the sintering time: K barely changes
  p.stop.density = 0;
  p.stop.steps = 1;
  Simulation probe(packing(), p);
  probe.step();
  const double limit = test::density_mass_step_limit(probe.last_system(), p, kR, probe.configuration().box_m);
  p.stop.steps = 600;
  for (double f : {0.5, 0.9, 1.1, 2.0}) {
    SimulationParams q = p;
    q.explicit_scheme.fixed_dt_s = f * limit;
    std::printf("dt = %.1f x 2/lambda_max = %.3g s\n", f, f * limit);
    const Summary s = run(packing(), q);
    if (f < 1) {
      EXPECT_EQ(s.failure, Failure::none) << s.failure_message;
    } else {
      EXPECT_TRUE(s.failure == Failure::diverged || s.failure == Failure::non_finite) << to_string(s.failure);
      EXPECT_EQ(s.stop_reason, "failure");
    }
  }
}

TEST(Stability, AdaptiveMassScaleBelowTheLimitDiverges) {
  // Adaptive masses scale with dt: stable by construction for mass_scale >= 3, unstable far below.
  for (double m : {3.0, 0.3}) {
    SimulationParams p = isothermal();
    p.scheme = "explicit";
    p.explicit_scheme.mass_scale = m;
    p.stop.steps = 600;
    std::printf("adaptive mass_scale %.1f\n", m);
    const Summary s = run(packing(), p);
    EXPECT_EQ(s.failure, m >= 3 ? Failure::none : Failure::diverged) << s.failure_message;
  }
}

TEST(Stability, RattlerWithoutBackgroundDragIsSingular) {
  const Configuration c = with_rattler();
  SimulationParams p = isothermal();
  p.quasi_static.background_drag = 0;
  const Summary s = run(c, p);
  EXPECT_EQ(s.failure, Failure::singular);
  EXPECT_NE(s.failure_message.find("particle 0 (Z = 0)"), std::string::npos) << s.failure_message;
  p.quasi_static.background_drag = 1e-9;  // the default drag holds the rattler
  EXPECT_EQ(run(c, p).failure, Failure::none);
}

TEST(Stability, ZeroTangentialViscosityBelowZ6IsSingular) {
  // Central contacts only: a Z0 = 5 network is a mechanism (rigid only from Z = 6), resisted by the
  // background drag alone. Both schemes stop with "singular" at once instead of crawling.
  for (const char* scheme : {"quasi_static", "explicit"}) {
    SimulationParams p = isothermal();
    p.scheme = scheme;
    p.material.tangential_viscosity_mu = 0;
    std::printf("%s, mu = 0\n", scheme);
    const Summary s = run(packing(), p);
    EXPECT_EQ(s.failure, Failure::singular) << s.failure_message;
    EXPECT_NE(s.failure_message.find("mechanism"), std::string::npos) << s.failure_message;
    EXPECT_EQ(s.steps, 0);
  }
}

TEST(Stability, VeryLargeQuasiStaticStepsStayFiniteButLoseAccuracy) {
  SimulationParams p = isothermal();
  p.quasi_static.step_control = StepControl::strain;
  p.quasi_static.max_step_strain = 1e-3;
  const Summary fine = run(packing(), p);
  ASSERT_EQ(fine.failure, Failure::none);
  p.quasi_static.max_step_strain = 0.1;  // the largest the parameter range admits
  const Summary coarse = run(packing(), p);
  EXPECT_EQ(coarse.failure, Failure::none) << coarse.failure_message;
  EXPECT_LT(coarse.steps, fine.steps / 20);
  std::printf("t_0.70: %.4g s (step 1e-3) vs %.4g s (step 0.1)\n", fine.time_to_density_s[0],
              coarse.time_to_density_s[0]);
}
