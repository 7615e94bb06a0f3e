#pragma once
// The explicit scheme's stability limit 2 / lambda_max(M^-1 K) for density-scaled masses
// (ExplicitOptions, mass_scaling = density), by power iteration on M^-1/2 K M^-1/2 of an
// assembled system. All particles must have the same radius R: the system's particle order (the
// Simulation's cell order) then does not matter for the masses.
#include <Eigen/Core>

#include "sinter/params.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/types.hpp"

namespace sinter::test {

inline double density_mass_step_limit(const QuasiStaticSystem& sys, const SimulationParams& p, double R,
                                      double box_m, int iterations = 3000) {
  Eigen::VectorXd m(sys.dofs());
  double msum = 0;
  const double mi = p.explicit_scheme.mass_scale * p.material.solid_density_kg_m3 * 4.0 / 3.0 * kPi * R * R * R;
  for (int i = 0; i < sys.particles(); ++i) {  // masses exactly as the scheme sets them
    m.segment<3>(6 * i).setConstant(mi);
    m.segment<3>(6 * i + 3).setConstant(0.4 * mi * R * R);
    msum += mi;
  }
  m[m.size() - 1] = msum * box_m * box_m / 4;
  const Eigen::VectorXd s = m.cwiseSqrt().cwiseInverse();
  Eigen::VectorXd v = Eigen::VectorXd::Random(sys.dofs());
  Eigen::VectorXd w(sys.dofs());
  double lambda = 0;
  for (int it = 0; it < iterations; ++it) {
    v.normalize();
    const Eigen::VectorXd sv = s.cwiseProduct(v);
    sys.apply(sv.data(), w.data());
    w = s.cwiseProduct(w);
    lambda = v.dot(w);
    v = w;
  }
  return 2 / lambda;
}

}  // namespace sinter::test
