#pragma once
// The variable-Z Riedel–Svoboda contact law as a small value type (MODEL.md sections 3-4):
// parameters fixed for one step (temperature, options, tables) and one inline evaluation per
// contact. The force/assembly loops are written once, elsewhere, around it.
#include <cmath>

#include "sinter/params.hpp"
#include "sinter/tables.hpp"
#include "sinter/types.hpp"

namespace sinter {

// Per-contact coefficients of the law.
struct ContactCoefficients {
  double s = 0;            // normalised distance at which the tables are read
  double z = 0;            // coordination used by the law
  double neck_ratio = 0;   // c / R*
  double neck_radius_m = 0;
  double sintering_force_N = 0;   // F_a > 0 pulls together
  double eta_n = 0, eta_t = 0;    // normal and tangential viscosities, N s/m
  bool out_of_range = false;      // a table with nonzero weight was read outside its trusted range
};

struct ContactLaw {
  const EquilibriumSurfaces* tables = nullptr;
  SurfaceViews views;  // of *tables, flat
  double surface_energy_J_m2 = 1.1;
  double kinetic_factor = 0;  // k_B T / (Omega delta D_b(T)), N s / m^4
  double mu = 0.027;
  TangentialLaw tangential_law = TangentialLaw::martin;
  SizeMapping size_mapping = SizeMapping::overlap;
  ContactZ contact_z = ContactZ::pair_mean;
  double z_fixed = 8;
  double z_global = 0;        // current mean Z of the packing (for ContactZ::global_mean)

  // Law parameters at temperature T for the given options.
  static ContactLaw at(const Material& m, const ModelOptions& o, const EquilibriumSurfaces& t,
                       double temperature_K, double mean_z);

  static double effective_radius(double ri, double rj) { return 2 * ri * rj / (ri + rj); }

  double normalised_distance(double ri, double rj, double rij, double r_star) const {
    return size_mapping == SizeMapping::overlap ? 2 - (ri + rj - rij) / r_star : rij / r_star;
  }

  double contact_z_of(double zi, double zj) const {
    switch (contact_z) {
      case ContactZ::pair_mean: return 0.5 * (zi + zj);
      case ContactZ::global_mean: return z_global;
      case ContactZ::fixed: default: return z_fixed;
    }
  }

  // ri, rj radii; rij centre distance; zi, zj coordination numbers of the two particles.
  ContactCoefficients evaluate(double ri, double rj, double rij, double zi, double zj) const {
    const double z = contact_z_of(zi, zj);
    return evaluate_weighted(ri, rj, rij, z, z_blend_weight(z));
  }
  // The same with the contact's Z and its blend weight w = z_blend_weight(z) given (the assembly
  // loop takes w from a small per-step table instead of evaluating the quartic per contact).
  ContactCoefficients evaluate_weighted(double ri, double rj, double rij, double z, double w) const {
    ContactCoefficients c;
    // R* = 2 ri rj / (ri + rj) and 1/R* from one division (a few ulp from the quotients).
    const double p = 2 * ri * rj, m = ri + rj, d = 1 / (p * m);
    const double r_star = p * p * d, inv_r_star = m * m * d;
    c.s = size_mapping == SizeMapping::overlap ? 2 - (m - rij) * inv_r_star : rij * inv_r_star;
    c.z = z;
    const SurfacePoint p6 = views.sc_at(c.s), p8 = views.bcc.at(c.s);
    c.neck_ratio = p6.X + (p8.X - p6.X) * w;
    const double fhat = p6.Fhat + (p8.Fhat - p6.Fhat) * w;
    c.out_of_range = (w != 1 && p6.out_of_range) || (w != 0 && p8.out_of_range);
    c.neck_radius_m = c.neck_ratio * r_star;
    c.sintering_force_N = surface_energy_J_m2 * r_star * fhat;
    const double c2 = c.neck_radius_m * c.neck_radius_m;
    const double k8 = kPi * kinetic_factor / 8;  // loop-invariant when the law is a local copy
    c.eta_n = c2 * c2 * k8;
    c.eta_t = tangential_law == TangentialLaw::martin ? c2 * (r_star * r_star) * (mu * k8) : mu * c.eta_n;
    return c;
  }
};

// delta D_b(T) = delta D_b0 exp(-Q_b / (R T)).
inline double grain_boundary_diffusivity(const Material& m, double temperature_K) {
  return m.dDb0_m3_s * std::exp(-m.Qb_J_mol / (kGasConstant * temperature_K));
}

inline ContactLaw ContactLaw::at(const Material& m, const ModelOptions& o,
                                 const EquilibriumSurfaces& t, double temperature_K,
                                 double mean_z) {
  ContactLaw law;
  law.tables = &t;
  law.views = SurfaceViews(t.sc, t.bcc);
  law.surface_energy_J_m2 = m.surface_energy_J_m2;
  law.kinetic_factor =
      kBoltzmann * temperature_K / (m.atomic_volume_m3 * grain_boundary_diffusivity(m, temperature_K));
  law.mu = m.tangential_viscosity_mu;
  law.tangential_law = o.tangential_law;
  law.size_mapping = o.size_mapping;
  law.contact_z = o.variant == ModelVariant::constant_z8 ? ContactZ::fixed : o.contact_z;
  law.z_fixed = o.variant == ModelVariant::constant_z8 ? 8.0 : o.z_fixed;
  law.z_global = mean_z;
  return law;
}

}  // namespace sinter
