// MODEL.md section 10: perfect sc (Z = 6) and bcc (Z = 8) lattices in the free box keep their
// coordination, have no tangential motion, and follow the one-contact ODE
//   ds/dt = -8 Omega dDb(T) gamma_s Fhat(s, Z) / (pi k T R^4 X(s, Z)^4),
// integrated here independently (RK4, fine fixed steps) with the same tables.
#include <gtest/gtest.h>

#include <cmath>

#include "sinter/contact_law.hpp"
#include "sinter/simulation.hpp"
#include "sinter/temperature.hpp"
#include "support/lattices.hpp"

using namespace sinter;

namespace {

double ode_rate(const SimulationParams& p, const SurfaceTable& table, double s, double T, double R) {
  const SurfacePoint pt = table(s);
  const double dDb = grain_boundary_diffusivity(p.material, T);
  return -8 * p.material.atomic_volume_m3 * dDb * p.material.surface_energy_J_m2 * pt.Fhat /
         (kPi * kBoltzmann * T * std::pow(R, 4) * std::pow(pt.X, 4));
}

// s(t) at each requested time by RK4 with step h.
std::vector<double> integrate_ode(const SimulationParams& p, const SurfaceTable& table, double s0,
                                  double R, const std::vector<double>& times, double h) {
  const TemperatureProgram prog(p.temperature);
  std::vector<double> out;
  double t = 0, s = s0;
  for (double target : times) {
    while (t < target) {
      const double dt = std::min(h, target - t);
      auto f = [&](double tt, double ss) { return ode_rate(p, table, ss, prog.at(tt), R); };
      const double k1 = f(t, s), k2 = f(t + dt / 2, s + dt / 2 * k1),
                   k3 = f(t + dt / 2, s + dt / 2 * k2), k4 = f(t + dt, s + dt * k3);
      s += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t += dt;
    }
    out.push_back(s);
  }
  return out;
}

struct LatticeCase {
  const char* name;
  bool bcc;
  int z;
  double stop_density;
};

class LatticeSintering : public ::testing::TestWithParam<LatticeCase> {};

TEST_P(LatticeSintering, FollowsOneContactOde) {
  const LatticeCase lc = GetParam();
  const double R = 75e-9, s0 = 2.0;
  const Configuration c = lc.bcc ? test::bcc_lattice(3, R, s0) : test::sc_lattice(4, R, s0);
  SimulationParams p;
  p.stop.density = lc.stop_density;
  p.quasi_static.integrator = Integrator::heun;
  p.quasi_static.max_step_strain = 1e-3;
  p.output.every_density = 0.01;
  Simulation sim(c, p);
  while (sim.step()) {
    // Coordination stays exactly Z; no tangential motion or rotation (round-off only).
    // Tolerance 1e-10 of the affine scale: u is compared with |edot| L, omega with |edot|.
    const auto& q = sim.last_solution();
    const double edot = std::abs(q[q.size() - 1]);
    for (Eigen::Index k = 0; k + 1 < q.size(); ++k)
      ASSERT_LE(std::abs(q[k]), 1e-10 * edot * (k % 6 < 3 ? c.box_m : 1.0)) << "dof " << k;
  }
  ASSERT_EQ(sim.summary().failure, Failure::none) << sim.summary().failure_message;
  ASSERT_EQ(sim.summary().stop_reason, "density");
  const auto& samples = sim.samples();
  ASSERT_GE(samples.size(), 10u);
  std::vector<double> times;
  for (const Sample& s : samples) {
    EXPECT_EQ(s.mean_z, lc.z) << "t = " << s.t_s;  // exact: integer counts
    EXPECT_EQ(s.z_histogram[lc.z], static_cast<int>(c.size()));
    times.push_back(s.t_s);
  }
  const auto& tables = shipped_equilibrium_surfaces();
  const std::vector<double> s_ode =
      integrate_ode(p, lc.bcc ? tables.bcc : tables.sc, s0, R, times, 0.05);
  // box edge over s: sc 4 spacings; bcc 3 cells of edge a = 2 d / sqrt(3)
  const double d_per_box = lc.bcc ? 6 / std::sqrt(3.0) * R : 4 * R;
  double worst = 0;
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const double s_sim = samples[k].box_m / d_per_box;  // nearest-neighbour distance / R
    worst = std::max(worst, std::abs(s_sim - s_ode[k]) / s_ode[k]);
  }
  EXPECT_LT(worst, 1e-4);  // MODEL.md section 10: relative 1e-4
  RecordProperty("worst_relative_error", std::to_string(worst));
  std::printf("%s: %zu samples, %ld steps, worst relative error in s %.3g\n", lc.name, samples.size(),
              sim.summary().steps, worst);
}

INSTANTIATE_TEST_SUITE_P(Lattices, LatticeSintering,
                         ::testing::Values(LatticeCase{"sc", false, 6, 0.78},
                                           LatticeCase{"bcc", true, 8, 0.88}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
