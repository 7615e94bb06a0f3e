#pragma once
// The probes' system: a packing's contacts at its file positions and the quasi-static system of
// the default law at temperature T_K (the run's first solve), as `Simulation` assembles it.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/params.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

namespace sinter::bench {

struct ProbeSystem {
  std::vector<ContactGeometry> contacts;
  std::vector<int> z;
  double mean_z = 0;
  QuasiStaticSystem sys;
};

inline void assemble_probe(const Configuration& c, const SimulationParams& p, double T_K, int threads,
                           ProbeSystem& out) {
  NeighborList nl;
  double rmax = 0;
  for (double r : c.radius_m) rmax = std::max(rmax, r);
  nl.build(c.position_m, c.radius_m, c.box_m, p.model.contact_eta, 0.05 * rmax, threads);
  nl.find_contacts(c.position_m, c.radius_m, c.box_m, out.contacts, threads);
  out.z.assign(c.size(), 0);
  for (const auto& g : out.contacts) ++out.z[g.i], ++out.z[g.j];
  out.mean_z = 2.0 * out.contacts.size() / c.size();
  const ContactLaw law = ContactLaw::at(p.material, p.model, shipped_equilibrium_surfaces(), T_K, out.mean_z);
  out.sys.rotational_drag_rel = p.quasi_static.rotational_drag;
  out.sys.assemble(out.contacts, c.radius_m, out.z, law, std::pow(c.box_m, 3), p.applied_pressure_Pa,
                   p.quasi_static.background_drag, Preconditioner::block_jacobi, threads);
}

using Clock = std::chrono::steady_clock;
inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// max |q - ref| / max |ref|: how far a preconditioner's solution is from block-Jacobi's.
inline double relative_difference(const Eigen::VectorXd& q, const Eigen::VectorXd& ref) {
  return (q - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff();
}

}  // namespace sinter::bench
