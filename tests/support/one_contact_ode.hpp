#pragma once
// The one-contact ODE of a perfect lattice (MODEL.md section 10), integrated independently:
//   ds/dt = -8 Omega dDb(T) gamma_s Fhat(s, Z) / (pi k T R^4 X(s, Z)^4)   (RK4, fixed steps).
#include <cmath>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/temperature.hpp"

namespace sinter::test {

inline double one_contact_rate(const SimulationParams& p, const SurfaceTable& table, double s, double T, double R) {
  const SurfacePoint pt = table(s);
  const double dDb = grain_boundary_diffusivity(p.material, T);
  return -8 * p.material.atomic_volume_m3 * dDb * p.material.surface_energy_J_m2 * pt.Fhat /
         (kPi * kBoltzmann * T * std::pow(R, 4) * std::pow(pt.X, 4));
}

// s(t) at each requested (ascending) time, RK4 with step h.
inline std::vector<double> integrate_one_contact(const SimulationParams& p, const SurfaceTable& table, double s0,
                                                 double R, const std::vector<double>& times, double h) {
  const TemperatureProgram prog(p.temperature);
  std::vector<double> out;
  double t = 0, s = s0;
  for (double target : times) {
    while (t < target) {
      const double dt = std::min(h, target - t);
      auto f = [&](double tt, double ss) { return one_contact_rate(p, table, ss, prog.at(tt), R); };
      const double k1 = f(t, s), k2 = f(t + dt / 2, s + dt / 2 * k1), k3 = f(t + dt / 2, s + dt / 2 * k2),
                   k4 = f(t + dt, s + dt * k3);
      s += dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
      t += dt;
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace sinter::test
