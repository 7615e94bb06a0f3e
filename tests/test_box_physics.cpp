// Exact checks of MODEL.md section 10 beyond the lattices: doublet rate and closed form, applied
// pressure, Herring scaling, temperature invariance.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iomanip>
#include <random>

#include "sinter/contact_law.hpp"
#include "sinter/simulation.hpp"
#include "sinter/temperature.hpp"
#include "support/lattices.hpp"
#include "support/temp_dir.hpp"

using namespace sinter;

namespace {

SimulationParams isothermal(double T) {
  SimulationParams p;
  p.temperature.start_K = T;
  p.temperature.segments.clear();
  return p;
}

// One Euler step, so that last_system() and last_solution() are the balance at the initial
// state, with the drag and CG tolerance the exact checks below are stated for (1e-9, 1e-8).
SimulationParams instantaneous_balance(SimulationParams p) {
  p.stop.steps = 1;
  p.quasi_static.integrator = Integrator::euler;
  p.quasi_static.step_control = StepControl::strain;
  p.quasi_static.background_drag = 1e-9;
  p.quasi_static.cg_tolerance = 1e-8;
  return p;
}

Configuration doublet(double R, double s0) {
  Configuration c;
  c.box_m = 12 * R;
  c.position_m = {Vec3(4 * R, 6 * R, 6 * R), Vec3(4 * R + s0 * R, 6 * R, 6 * R)};
  c.radius_m = {R, R};
  return c;
}

double pair_distance(const Simulation& sim) {
  const Configuration c = sim.configuration();
  return minimum_image(c.position_m[1] - c.position_m[0], c.box_m).norm();
}

}  // namespace

TEST(Doublet, ApproachRateIsSinteringForceOverNormalViscosity) {
  const double R = 75e-9;
  SimulationParams p = instantaneous_balance(isothermal(1500));
  Simulation sim(doublet(R, 1.95), p);
  sim.step();
  const QuasiStaticSystem& sys = sim.last_system();
  ASSERT_EQ(sys.rows().size(), 1u);
  const ContactRow& row = sys.rows()[0];
  const double vn = sys.relative_velocity(0, sim.last_solution().data()).dot(Vec3(row.nx, row.ny, row.nz));
  // v_n = -F_a / eta_n to 1e-8 (background drag 1e-9 and CG tolerance 1e-8 perturb it).
  EXPECT_NEAR(vn, -sys.sintering_force()[0] / row.eta_n, 1e-8 * std::abs(vn));
  EXPECT_LT(vn, 0);
}

TEST(Doublet, ConstantForceClosedForm) {
  // Table with X = sqrt(2 - s) (c^2 = R delta) and a constant Fhat: then eta_n ~ delta^2 and
  // delta^3 = delta0^3 + 24 gamma_s Fhat t / (pi R kin), kin = k T / (Omega dDb).
  const sinter::test::TempDir tmp;
  const std::string path = tmp.file("doublet_table.csv");
  const double fhat = 2.0;
  {
    std::ofstream f(path);
    f << "lattice,Z,psi_deg,s,branch,X,Fhat,trusted\n";
    for (const char* lat : {"sc", "bcc"}) {
      if (std::string(lat) == "sc")
        for (double s : {1.40, 1.45, 1.50}) f << lat << ",6,60," << s << ",closed_pores," << std::sqrt(2 - s) << "," << fhat << ",1\n";
      for (int k = 0; k <= 95; ++k) {
        const double s = 1.52 + 0.005 * k;
        f << lat << "," << (std::string(lat) == "sc" ? 6 : 8) << ",60," << s << ",open_pores,"
          << std::setprecision(17) << std::sqrt(2 - s) << "," << fhat << ",1\n";
      }
    }
  }
  const double R = 75e-9, T = 1500, s0 = 1.98;
  SimulationParams p = isothermal(T);
  p.model.table_path = path;
  p.quasi_static.integrator = Integrator::heun;
  p.quasi_static.step_control = StepControl::strain;  // fine fixed-strain steps: many checks
  p.quasi_static.max_step_strain = 2e-4;
  const double kin = kBoltzmann * T / (p.material.atomic_volume_m3 * grain_boundary_diffusivity(p.material, T));
  const double rate = 24 * p.material.surface_energy_J_m2 * fhat / (kPi * R * kin);
  const double d0 = (2 - s0) * R, d_end = 0.07 * R;
  p.stop.time_s = (std::pow(d_end, 3) - std::pow(d0, 3)) / rate;
  p.stop.density = 0;
  Simulation sim(doublet(R, s0), p);
  double worst = 0;
  int checks = 0;
  while (sim.step()) {
    const double t = sim.summary().final_time_s;
    const double delta = 2 * R - pair_distance(sim);
    const double exact = std::cbrt(std::pow(d0, 3) + rate * t);
    worst = std::max(worst, std::abs(delta - exact) / exact);
    ++checks;
  }
  ASSERT_EQ(sim.summary().failure, Failure::none) << sim.summary().failure_message;
  EXPECT_GT(checks, 50);
  // Relative 1e-4 in delta: spline of sqrt(2 - s) (knots 0.005 apart) and Heun steps of 2e-4 R.
  EXPECT_LT(worst, 1e-4);
  std::printf("doublet closed form: %d steps, worst relative error in delta %.3g\n", checks, worst);
}

TEST(AppliedPressure, ScContactForceEqualsMinusPressureTimesSpacingSquared) {
  const double R = 75e-9, s = 1.95, p_applied = 2e6;
  SimulationParams p = instantaneous_balance(isothermal(1500));
  p.applied_pressure_Pa = p_applied;
  Simulation sim(test::sc_lattice(4, R, s), p);
  sim.step();
  const QuasiStaticSystem& sys = sim.last_system();
  const double d = s * R;
  ASSERT_EQ(sys.rows().size(), 192u);
  for (std::size_t c = 0; c < sys.rows().size(); ++c) {
    const ContactRow& row = sys.rows()[c];
    const double vn = sys.relative_velocity(c, sim.last_solution().data()).dot(Vec3(row.nx, row.ny, row.nz));
    const double force = sys.sintering_force()[c] + row.eta_n * vn;  // > 0 pulls together
    // Macroscopic stress -p carried by 3 contacts per particle of volume d^3: F = -p d^2 (1e-7).
    EXPECT_NEAR(force, -p_applied * d * d, 1e-7 * p_applied * d * d) << "contact " << c;
  }
}

TEST(HerringScaling, DoublingSizesMultipliesTimesBy16) {
  SimulationParams p = isothermal(1600);
  p.stop.density = 0.86;
  Simulation a(test::bcc_lattice(3, 75e-9, 2.0), p);
  Simulation b(test::bcc_lattice(3, 150e-9, 2.0), p);
  a.run({});
  b.run({});
  for (int k = 0; k < 4; ++k) {
    const double ta = a.summary().time_to_density_s[k], tb = b.summary().time_to_density_s[k];
    ASSERT_TRUE(std::isfinite(ta) && std::isfinite(tb)) << k;
    EXPECT_NEAR(tb / ta, 16.0, 16e-3) << "density " << kSummaryDensities[k];  // MODEL.md: 1e-3
  }
}

TEST(TemperatureInvariance, RampedRunEqualsIsothermalRunInEquivalentTime) {
  // A jittered sc lattice (tangential motion and rotations present), ramped (default program)
  // against isothermal at T_ref = 1350 C, compared at equal equivalent time
  // Theta(t) = int phi(T(t')) dt' / phi(T_ref), phi = dDb / (k T).
  const double R = 75e-9;
  const Configuration c = test::jittered_sc_lattice(5, R, 1.99, 0.004, 2);
  SimulationParams ramp;
  ramp.stop.density = 0.76;
  ramp.quasi_static.integrator = Integrator::heun;
  ramp.quasi_static.step_control = StepControl::strain;
  ramp.quasi_static.max_step_strain = 5e-4;
  const double T_ref = 1350 + 273.15;
  SimulationParams iso = ramp;
  iso.temperature.start_K = T_ref;
  iso.temperature.segments.clear();
  Simulation a(c, ramp), b(c, iso);
  a.run({});
  b.run({});
  ASSERT_EQ(a.summary().failure, Failure::none) << a.summary().failure_message;
  const TemperatureProgram prog(ramp.temperature);
  auto phi = [&](double T) { return grain_boundary_diffusivity(ramp.material, T) / (kBoltzmann * T); };
  auto theta = [&](double t) {  // Simpson, 20000 intervals
    const int n = 20000;
    double s = phi(prog.at(0)) + phi(prog.at(t));
    for (int k = 1; k < n; ++k) s += (k % 2 ? 4 : 2) * phi(prog.at(t * k / n));
    return s * t / (3 * n) / phi(T_ref);
  };
  int compared = 0;
  for (int k = 0; k < 4; ++k) {
    const double tr = a.summary().time_to_density_s[k], ti = b.summary().time_to_density_s[k];
    if (!std::isfinite(tr)) continue;
    ++compared;
    EXPECT_NEAR(theta(tr), ti, 1e-4 * ti) << "density " << kSummaryDensities[k];  // relative 1e-4
    std::printf("density %.2f: ramped t %.1f s -> Theta %.4f s; isothermal %.4f s\n", kSummaryDensities[k], tr,
                theta(tr), ti);
  }
  EXPECT_GE(compared, 2);
}
