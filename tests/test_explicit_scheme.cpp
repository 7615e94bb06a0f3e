// The explicit scheme (velocity Verlet, scaled masses): convergence to the exact one-contact ODE as
// the step (and with it the adaptive mass) goes to zero, agreement with the quasi-static scheme on
// a random packing, and the measured stability limit against 2 / lambda_max(M^-1 K).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sinter/packing_generator.hpp"
#include "sinter/simulation.hpp"
#include "support/explicit_limit.hpp"
#include "support/lattices.hpp"
#include "support/one_contact_ode.hpp"

using namespace sinter;

namespace {

SimulationParams explicit_params(double step_strain) {
  SimulationParams p;
  p.scheme = "explicit";
  p.temperature.start_K = 1600;  // isothermal: the step follows the displacement criterion only
  p.temperature.segments.clear();
  p.explicit_scheme.max_step_strain = step_strain;
  p.output.every_density = 0.005;
  return p;
}

// Worst relative error in s = d/R against the ODE over the samples of an sc lattice run.
double sc_error(const SimulationParams& p, long* steps) {
  const double R = 75e-9;
  Simulation sim(test::sc_lattice(4, R, 2.0), p);
  sim.run({});
  EXPECT_EQ(sim.summary().failure, Failure::none) << sim.summary().failure_message;
  *steps = sim.summary().steps;
  std::vector<double> times;
  for (const Sample& s : sim.samples()) times.push_back(s.t_s);
  const auto ode = test::integrate_one_contact(p, shipped_equilibrium_surfaces().sc, 2.0, R, times, 0.01);
  double worst = 0;
  for (std::size_t k = 0; k < times.size(); ++k)
    worst = std::max(worst, std::abs(sim.samples()[k].box_m / (4 * R) - ode[k]) / ode[k]);
  return worst;
}

double rho_at(const std::vector<Sample>& s, double t) {
  for (std::size_t k = 1; k < s.size(); ++k)
    if (s[k].t_s >= t) {
      const double a = (t - s[k - 1].t_s) / (s[k].t_s - s[k - 1].t_s);
      return s[k - 1].density + a * (s[k].density - s[k - 1].density);
    }
  return s.back().density;
}

}  // namespace

TEST(ExplicitScheme, ConvergesToTheOneContactOdeAtFirstOrder) {
  std::vector<double> err;
  for (double strain : {2e-3, 1e-3, 5e-4}) {
    SimulationParams p = explicit_params(strain);
    p.stop.density = 0.70;
    long steps = 0;
    err.push_back(sc_error(p, &steps));
    std::printf("step strain %.1e: %ld steps, worst relative error in s %.3e\n", strain, steps, err.back());
  }
  // First order: halving the step (and the adaptive mass with it) halves the error; accept a
  // ratio 0.4-0.65 per halving, and the finest run within 1e-3 of the ODE.
  for (std::size_t k = 1; k < err.size(); ++k) {
    EXPECT_GT(err[k] / err[k - 1], 0.4);
    EXPECT_LT(err[k] / err[k - 1], 0.65);
  }
  EXPECT_LT(err.back(), 1e-3);
}

TEST(ExplicitScheme, StabilityLimitMatchesTwoOverLambdaMax) {
  // Fixed (density-scaled) masses, fixed steps: the step at which the run blows up against
  // 2 / lambda_max(M^-1 K) of the assembled damping matrix at t = 0 (power iteration).
  const double R = 75e-9;
  const Configuration c = test::jittered_sc_lattice(4, R, 1.99, 0.004, 4);
  SimulationParams p = explicit_params(1e-3);
  p.explicit_scheme.mass_scaling = MassScaling::density;
  p.explicit_scheme.mass_scale = 1e17;  // steps short against the sintering time: K barely changes in a run
  p.stop.density = 0;
  p.stop.steps = 1;
  Simulation probe(c, p);
  probe.step();
  // The system's particle order is the Simulation's sorted order; all radii are equal here.
  const double dt_est = test::density_mass_step_limit(probe.last_system(), p, R, probe.configuration().box_m);
  double first_failing = 0, last_stable = 0;
  for (double f : {0.5, 0.7, 0.85, 0.95, 1.05, 1.2, 1.4, 1.7, 2.0, 2.5}) {
    SimulationParams q = p;
    q.explicit_scheme.fixed_dt_s = f * dt_est;
    q.stop.steps = 400;
    Simulation sim(c, q);
    sim.run({});
    const Failure fl = sim.summary().failure;
    std::printf("dt = %.2f x 2/lambda_max (%.3g s): %s %s\n", f, f * dt_est, to_string(fl).c_str(), sim.summary().failure_message.c_str());
    if (fl == Failure::none) {
      last_stable = f;
      for (const Sample& smp : sim.samples()) ASSERT_TRUE(std::isfinite(smp.density));
    } else {
      EXPECT_TRUE(fl == Failure::diverged || fl == Failure::non_finite) << to_string(fl);
      if (first_failing == 0) first_failing = f;
    }
  }
  ASSERT_GT(first_failing, 0) << "no step blew up";
  // The measured limit (between the last stable and the first failing factor) within a factor 1.5.
  EXPECT_GE(first_failing, 1 / 1.5);
  EXPECT_LE(last_stable, 1.5);
  EXPECT_LT(last_stable, first_failing);
}

TEST(ExplicitScheme, AgreesWithQuasiStaticOnARandomPacking) {
  PackingParams pp;
  pp.n_particles = 2000;
  pp.density = 0.556;
  pp.target_z = 5;
  pp.seed = 3;
  const Configuration c = generate_packing(pp);
  SimulationParams qs;
  qs.stop.density = 0.66;
  qs.quasi_static.integrator = Integrator::heun;
  qs.quasi_static.max_step_strain = 5e-4;
  qs.output.every_time_s = 5;
  qs.output.every_density = 0.001;
  SimulationParams ex = qs;
  ex.scheme = "explicit";
  ex.explicit_scheme.max_step_strain = 1.25e-4;
  Simulation a(c, qs), b(c, ex);
  a.run({});
  b.run({});
  ASSERT_EQ(a.summary().failure, Failure::none) << a.summary().failure_message;
  ASSERT_EQ(b.summary().failure, Failure::none) << b.summary().failure_message;
  double worst = 0;
  for (const Sample& s : b.samples())
    if (s.t_s <= a.samples().back().t_s) worst = std::max(worst, std::abs(s.density - rho_at(a.samples(), s.t_s)));
  std::printf("explicit %ld steps vs quasi-static %ld steps: max |drho| = %.4f\n", b.summary().steps,
              a.summary().steps, worst);
  EXPECT_LT(worst, 0.002);  // issue 5: both converged, within 0.002 in density over the run
}
