// MODEL.md section 10: perfect sc (Z = 6) and bcc (Z = 8) lattices in the free box keep their
// coordination, have no tangential motion, and follow the one-contact ODE (support/one_contact_ode.hpp),
// integrated independently (RK4, fine fixed steps) with the same tables.
#include <gtest/gtest.h>

#include <cmath>

#include "sinter/contact_law.hpp"
#include "sinter/simulation.hpp"
#include "sinter/temperature.hpp"
#include "support/lattices.hpp"
#include "support/one_contact_ode.hpp"

using namespace sinter;

namespace {

struct LatticeCase {
  const char* name;
  bool bcc;
  int z;
  double stop_density;
  StepControl control;
  double psi_deg = 60;  // selects the shipped table (solver/data/psi<angle>.csv)
  double step = 0;      // > 0: the error tolerance (error) or the step strain (strain) instead of 3e-4 / 1e-3
};

class LatticeSintering : public ::testing::TestWithParam<LatticeCase> {};

TEST_P(LatticeSintering, FollowsOneContactOde) {
  const LatticeCase lc = GetParam();
  const double R = 75e-9, s0 = 2.0;
  const Configuration c = lc.bcc ? test::bcc_lattice(3, R, s0) : test::sc_lattice(4, R, s0);
  SimulationParams p;
  p.material.dihedral_psi_deg = lc.psi_deg;
  p.stop.density = lc.stop_density;
  p.quasi_static.integrator = Integrator::heun;
  p.quasi_static.step_control = lc.control;
  p.quasi_static.max_step_strain = 1e-3;  // the strain case's step
  if (lc.step > 0 && lc.control == StepControl::error) p.quasi_static.error_tolerance = lc.step;
  if (lc.step > 0 && lc.control == StepControl::strain) p.quasi_static.max_step_strain = lc.step;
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
  const auto& tables = shipped_equilibrium_surfaces(lc.psi_deg);
  const std::vector<double> s_ode =
      test::integrate_one_contact(p, lc.bcc ? tables.bcc : tables.sc, s0, R, times, 0.05);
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
                         ::testing::Values(LatticeCase{"sc", false, 6, 0.78, StepControl::strain},
                                           LatticeCase{"bcc", true, 8, 0.88, StepControl::strain},
                                           LatticeCase{"sc_error_control", false, 6, 0.78, StepControl::error},
                                           LatticeCase{"bcc_error_control", true, 8, 0.88, StepControl::error},
                                           // psi60 bcc through its pore closure: the force ramps
                                           // from the open- to the closed-pore branch over s =
                                           // 1.81-1.80 (density 0.913-0.929); stop at 0.945
                                           // (s = 1.792, trusted). The steep switch costs accuracy:
                                           // at the defaults (error 3e-4, strain 1e-3) 2.7e-4 and
                                           // 9e-6 relative in s (as a jump: 1.3e-4 and 3.7e-4), so
                                           // these cases take error 5e-5 and strain 1e-4 (5.5e-5,
                                           // 6.3e-5).
                                           LatticeCase{"bcc_closed_pores", true, 8, 0.945, StepControl::strain, 60, 1e-4},
                                           LatticeCase{"bcc_closed_pores_error_control", true, 8, 0.945,
                                                       StepControl::error, 60, 5e-5},
                                           // Other shipped angles: stop inside each table's trusted
                                           // range (sc open from s = 1.77, density 0.755, at both;
                                           // bcc open from 1.79 / 1.82, density 0.949 / 0.903).
                                           LatticeCase{"sc_psi45", false, 6, 0.74, StepControl::strain, 45},
                                           LatticeCase{"bcc_psi45", true, 8, 0.88, StepControl::strain, 45},
                                           LatticeCase{"sc_psi75", false, 6, 0.74, StepControl::strain, 75},
                                           LatticeCase{"bcc_psi75", true, 8, 0.87, StepControl::strain, 75},
                                           // psi75 bcc through its pore closure: the ramp over s =
                                           // 1.81-1.80 (density 0.918-0.949), stop at 0.955 (s =
                                           // 1.786, closed pores trusted from 1.78), as psi60's.
                                           LatticeCase{"bcc_psi75_closed_pores", true, 8, 0.955, StepControl::strain, 75, 1e-4}),
                         [](const auto& info) { return std::string(info.param.name); });

}  // namespace
