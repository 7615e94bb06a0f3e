#pragma once
// The variable-Z Riedel–Svoboda contact law as a small value type (MODEL.md sections 3-4):
// parameters fixed for one step (temperature, options, tables) and one inline evaluation per
// contact. The force/assembly loops are written once, elsewhere, around it.
#include <array>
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

// The law's constants for one step, in the number type T (doubles, or broadcast to lanes).
template <class T>
struct LawConstants {
  T surface_energy, k8, mu_k8, mu;  // k8 = pi k_B T / (8 Omega delta D_b)
  bool overlap, martin;             // size mapping overlap; tangential law martin
};

template <class T, class Mask>
struct LawTerms {
  T s, neck_ratio, neck_radius, sintering_force, eta_n, eta_t;
  Mask out_of_range;
};

// MODEL.md sections 3-4 for one contact, in the number type T: doubles (ContactLaw::evaluate),
// or one contact per lane (the vector kernels of the law pass, solver/src/law_pass.cpp), where
// `views` is the law's SurfaceViews broadcast. ri, rj radii, rij centre distance, w the blend
// weight of the contact's Z (z_blend_weight).
template <class Views, class T>
[[gnu::always_inline]] inline auto law_terms(const Views& views, const LawConstants<T>& k, T ri, T rj, T rij, T w) {
  // R* = 2 ri rj / (ri + rj) and 1/R* from one division (a few ulp from the quotients).
  const T p = T(2.0) * ri * rj, m = ri + rj, d = T(1.0) / (p * m);
  const T r_star = p * p * d, inv_r_star = m * m * d;
  const T s = k.overlap ? neg_mul_add(m - rij, inv_r_star, T(2.0)) : rij * inv_r_star;
  // Each lattice: its branches at s, switched; at negative weight (Z > 8 for sc, Z < 6 for bcc)
  // on its open branch when open_scale is 1e300 (ZExtrapolationBranch).
  const T scale(views.open_scale);
  const auto p6 = read_lattice(views.sc, views.sc_switch, s, clamp01((w - T(1.0)) * scale));
  const auto p8 = read_lattice(views.bcc, views.bcc_switch, s, clamp01((T(0.0) - w) * scale));
  const T neck_ratio = mul_add(p8.X - p6.X, w, p6.X);
  const T fhat = mul_add(p8.F - p6.F, w, p6.F);
  // A table counts only where its weight is nonzero.
  const auto out_of_range = mask_or(mask_and(p6.out_of_range, w != T(1.0)), mask_and(p8.out_of_range, w != T(0.0)));
  const T neck_radius = neck_ratio * r_star, c2 = neck_radius * neck_radius;
  const T eta_n = c2 * c2 * k.k8;
  const T eta_t = k.martin ? c2 * (r_star * r_star) * k.mu_k8 : k.mu * eta_n;
  return LawTerms<T, decltype(out_of_range)>{s, neck_ratio, neck_radius, k.surface_energy * r_star * fhat,
                                             eta_n, eta_t, out_of_range};
}

// The centre distance s = d/R at which a lattice of equal grains of volume 4 pi R^3 / 3 is fully
// dense (its cell volume equals the grain's): sc s^3 = 4 pi / 3, bcc 4 s^3 / (3 sqrt 3) = 4 pi / 3.
// Below it the lattice holds no pore at all, so no table of that lattice can have data there.
inline constexpr double kScFullDensityS = 1.6119919540164696;   // cbrt(4 pi / 3)
inline constexpr double kBccFullDensityS = 1.7588825220236102;  // cbrt(pi sqrt 3)

// The out-of-range evaluations by where s lies (issue 17), each in the first class it fits.
// Bounds are a table's: a lattice's lowest trusted s is its closed branch's lo (if it has one),
// its highest its open branch's hi, so s in the gap between the two branches is `other`.
struct OutOfRangeClasses {
  long held = 0;        // s below the hold point of a table with nonzero weight (no neck left)
  long no_lattice = 0;  // s below the full-density s of a lattice with nonzero weight
  long below_sc = 0;    // sc weighted (w != 1), s below sc's lowest trusted s: data could exist
  long below_bcc = 0;   // bcc weighted (w != 0), s below bcc's lowest trusted s: data could exist
  long above = 0;       // s above the highest trusted s of a table with nonzero weight
  long other = 0;       // the rest: a lattice's gap between its closed and open branches, NaN s
  // The classes in this order under these names (the store's columns and the worker's keys are
  // "oor_" + name).
  static constexpr std::array<const char*, 6> kNames{"held", "no_lattice", "below_sc", "below_bcc", "above", "other"};
  std::array<long, 6> counts() const { return {held, no_lattice, below_sc, below_bcc, above, other}; }
  static OutOfRangeClasses from_counts(const std::array<long, 6>& c) { return {c[0], c[1], c[2], c[3], c[4], c[5]}; }
  long total() const { return held + no_lattice + below_sc + below_bcc + above + other; }
  OutOfRangeClasses& operator+=(const OutOfRangeClasses& o) {
    held += o.held, no_lattice += o.no_lattice, below_sc += o.below_sc, below_bcc += o.below_bcc,
        above += o.above, other += o.other;
    return *this;
  }
};

template <class Mask>
struct OutOfRangeMasks {
  Mask held, no_lattice, below_sc, below_bcc, above, other;
};

// The classes of OutOfRangeClasses as masks, disjoint and together `out_of_range` (law_terms's),
// in the number type T of law_terms (the law pass counts them).
template <class Views, class T, class Mask>
[[gnu::always_inline]] inline OutOfRangeMasks<Mask> classify_out_of_range(const Views& views, T s, T w,
                                                                          Mask out_of_range) {
  const auto sc = w != T(1.0), bcc = w != T(0.0);
  const Mask held_if = mask_or(mask_and(sc, views.sc[0].hold > s), mask_and(bcc, views.bcc[0].hold > s));
  const Mask held = mask_and(held_if, out_of_range);
  Mask rest = and_not(held_if, out_of_range);
  const Mask no_lattice_if = mask_or(mask_and(sc, T(kScFullDensityS) > s), mask_and(bcc, T(kBccFullDensityS) > s));
  const Mask no_lattice = mask_and(no_lattice_if, rest);
  rest = and_not(no_lattice_if, rest);
  const Mask below_sc_if = mask_and(sc, views.sc[0].lo > s);
  const Mask below_sc = mask_and(below_sc_if, rest);
  rest = and_not(below_sc_if, rest);
  const Mask below_bcc_if = mask_and(bcc, views.bcc[0].lo > s);
  const Mask below_bcc = mask_and(below_bcc_if, rest);
  rest = and_not(below_bcc_if, rest);
  const Mask above_if = mask_or(mask_and(sc, s > views.sc[1].hi), mask_and(bcc, s > views.bcc[1].hi));
  const Mask above = mask_and(above_if, rest);
  return {held, no_lattice, below_sc, below_bcc, above, and_not(above_if, rest)};
}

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

  // s of a pair under a size mapping (law_terms computes the same in its number type).
  static double normalised_distance(SizeMapping m, double ri, double rj, double rij, double r_star) {
    return m == SizeMapping::overlap ? 2 - (ri + rj - rij) / r_star : rij / r_star;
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
    const auto t = law_terms(views, constants(), ri, rj, rij, w);
    return {t.s, z, t.neck_ratio, t.neck_radius, t.sintering_force, t.eta_n, t.eta_t, t.out_of_range};
  }

  // Loop-invariant when the law is a local copy.
  LawConstants<double> constants() const {
    const double k8 = kPi * kinetic_factor / 8;
    return {surface_energy_J_m2, k8, mu * k8, mu, size_mapping == SizeMapping::overlap,
            tangential_law == TangentialLaw::martin};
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
  law.views = SurfaceViews(t.sc, t.bcc, o.branch_switch == BranchSwitch::ramp);
  if (o.z_extrapolation_branch == ZExtrapolationBranch::switched) law.views.open_scale = 0;
  if (o.table_extrapolation == TableExtrapolation::hold_force)
    for (BranchView* v : {&law.views.sc[0], &law.views.sc[1], &law.views.bcc[0], &law.views.bcc[1]})
      v->dF[0] = v->dF[1] = 0;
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
