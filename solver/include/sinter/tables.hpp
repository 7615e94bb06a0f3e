#pragma once
// Equilibrium-surface tables: neck radius X = c/R and sintering force Fhat = F_a/(gamma_s R) as
// functions of s = d/R for the sc (Z = 6) and bcc (Z = 8) unit cells (MODEL.md section 4).
//
// Treatment (documented in docs/model-choices.md):
//  - only rows with trusted = 1 are used; each branch gets a natural cubic spline through them,
//    tabulated with its slope on a uniform grid and read back by cubic Hermite interpolation;
//  - sc has two branches (closed pores s <= 1.71, open pores s >= 1.74) with a physical jump of
//    the force between the last closed-pore row and the first open-pore row of the data (1.71
//    and 1.72); the switch is spread linearly over that interval (the data do not place it
//    closer), or kept as a jump at its midpoint s_jump = 1.715 (model.branch_switch = jump);
//    a table may give bcc a closed-pore branch too, switched the same way; where a table's
//    branches overlap (metastable rows past the switch), the lower energy_grain at each common s
//    says which is the equilibrium, and the switch lies between the last closed and the first
//    open equilibrium;
//  - beyond a branch's trusted range the value is extrapolated linearly with the end slope and
//    the evaluation is flagged out of range (counted by the caller); below s = kHoldBelowS the
//    value is held at its extrapolation there (an overlap of half R* and more: no neck left).
#include <algorithm>
#include <string>
#include <vector>

#include "sinter/lane_ops.hpp"

namespace sinter {

inline constexpr double kHoldBelowS = 1.5;  // where the porosity 1 - pi sqrt(3) / s^3 is -0.61

struct SurfacePoint {
  double X = 0, Fhat = 0;
  bool out_of_range = false;
};

struct alignas(64) SurfaceCell {
  double X[4], F[4];  // cubic coefficients in t = (s - s_k) / h on [s_k, s_k+1]: one cache line
};

// The cell that u = (s - lo) / h falls in (k = trunc u), its coefficients and t = u - k: for
// doubles here; solver/src/lanes.hpp reads one cell per lane.
template <class T>
struct CellAt {
  T t, X[4], F[4];
};
inline CellAt<double> cell_at(const SurfaceCell* cell, double u) {
  const int k = static_cast<int>(u);  // <= n - 1: the last cell is the constant at hi
  const SurfaceCell& c = cell[k];
  return {u - k, {c.X[0], c.X[1], c.X[2], c.X[3]}, {c.F[0], c.F[1], c.F[2], c.F[3]}};
}

template <class T>
T horner(const T (&a)[4], T t) {
  return mul_add(mul_add(mul_add(a[3], t, a[2]), t, a[1]), t, a[0]);
}

template <class T, class Mask>
struct BranchRead {
  T X, F;
  Mask in_range;  // s in the trusted range [lo, hi]
};

// One branch read at s, in the number type T: a BranchView and a double (BranchView::at), or
// the same view broadcast to lanes and one contact per lane (the vector kernels of the law
// pass). Branch-free: s is held at `hold`, the cubic is read at s clamped to [lo, hi], and the
// end slope carries it on outside (exact: the cubic's value at lo is the value there). NaN s
// reads a finite cell and gives NaN values. Always inlined: GCC 12 otherwise calls it out of
// line from the scalar loop.
template <class View, class T>
[[gnu::always_inline]] inline auto read_branch(const View& v, T s) {
  const T se = lane_max(s, v.hold), sc = lane_min(lane_max(se, v.lo), v.hi), e = se - sc;
  const auto c = cell_at(v.cell, (sc - v.lo) * v.inv_h);
  const auto above = se > v.hi;
  const T nan = T(0.0) * s;
  const T X = mul_add(pick(v.dX, above), e, horner(c.X, c.t)) + nan;
  const T F = mul_add(pick(v.dF, above), e, horner(c.F, c.t)) + nan;
  return BranchRead<T, decltype(above)>{X, F, mask_and(s >= v.lo, s <= v.hi)};
}

// What a contact loop needs of one branch, flat (a law copies it; no pointer chasing per read).
struct BranchView {
  double lo = 0, hi = 0, inv_h = 0, hold = 0;  // trusted range, 1 / grid step, hold point
  double dX[2] = {}, dF[2] = {};               // end slopes at lo and hi (linear extension)
  const SurfaceCell* cell = nullptr;
  SurfacePoint at(double s) const {
    const auto r = read_branch(*this, s);
    return {r.X, r.F, !r.in_range};
  }
};

class SurfaceBranch {
 public:
  // Knots s (ascending), values X and Fhat at the knots.
  SurfaceBranch(const std::vector<double>& s, const std::vector<double>& X,
                const std::vector<double>& F, double grid_step = 1e-4);
  SurfacePoint operator()(double s) const { return view().at(s); }
  double lo() const { return lo_; }
  double hi() const { return hi_; }
  BranchView view() const;

 private:
  double lo_ = 0, hi_ = 0, h_ = 0, inv_h_ = 0;
  double dX_lo_ = 0, dF_lo_ = 0, dX_hi_ = 0, dF_hi_ = 0;  // end slopes (linear extrapolation)
  int n_ = 0;                                             // grid nodes
  std::vector<SurfaceCell> cell_;                         // n_ - 1 cells and the constant at hi
};

// The weight u of branch 1 (open pores) at s, u = clamp((s - a) inv + b, 0, 1): a ramp from
// a = switch_lo to switch_hi (inv = 1 / width, b = 0), a jump at a = s_jump (inv = 1e300, b = 1:
// branch 1 from s_jump on, as a comparison would), or branch 0 alone (all zero).
struct BranchSwitchView {
  double a = 0, inv = 0, b = 0;
};

// Two branches read at s and blended by the switch weight, in the number type T (as
// read_branch), the open-pore weight at least open_floor (1: the open branch alone). A blended
// value is out of range where either branch with nonzero weight is.
template <class T, class Mask>
struct LatticeRead {
  T X, F;
  Mask out_of_range;
};
template <class View, class Switch, class T>
[[gnu::always_inline]] inline auto read_lattice(const View (&b)[2], const Switch& sw, T s, T open_floor) {
  const auto r0 = read_branch(b[0], s), r1 = read_branch(b[1], s);
  const T u = lane_max(clamp01(mul_add(s - sw.a, sw.inv, sw.b)), open_floor);
  const T v = T(1.0) - u;
  // u r1 + (1 - u) r0: exactly one branch's value where u is 0 or 1.
  const T X = mul_add(r1.X, u, v * r0.X), F = mul_add(r1.F, u, v * r0.F);
  const auto out = mask_or(and_not(r0.in_range, v != T(0.0)), and_not(r1.in_range, u != T(0.0)));
  return LatticeRead<T, decltype(out)>{X, F, out};
}

// One lattice: one or two branches, switched between the last row of branch 0 (closed pores)
// and the first row of branch 1 (open pores), s_jump their midpoint.
struct SurfaceTable {
  int z = 0;
  std::vector<SurfaceBranch> branches;
  double switch_lo = 0, switch_hi = 0;  // used when there are two branches
  double s_jump() const { return 0.5 * (switch_lo + switch_hi); }  // where the jump law switches
  // ramp: the switch spread over [switch_lo, switch_hi] (the default law); false: the jump.
  BranchSwitchView switch_view(bool ramp = true) const;
  SurfacePoint at(double s, bool ramp = true) const;
  SurfacePoint operator()(double s) const { return at(s); }
};

// Both lattices flat, for the contact law: each as its two branches and their switch (one
// branch: both the same).
struct SurfaceViews {
  BranchView sc[2], bcc[2];
  BranchSwitchView sc_switch, bcc_switch;
  // The open-pore weight floor of a lattice at blend weight share x < 0 is min(1, -x open_scale):
  // 1e300 reads a negatively weighted lattice on its open branch (ZExtrapolationBranch::
  // open_pores), 0 switches it like the other.
  double open_scale = 1e300;
  SurfaceViews() = default;
  SurfaceViews(const SurfaceTable& sc_table, const SurfaceTable& bcc_table, bool ramp = true);
};

struct EquilibriumSurfaces {
  SurfaceTable sc, bcc;  // Z = 6 and Z = 8
  double psi_deg = 60;
  std::string source;    // file it was read from
};

// Loads psi60.csv-format data (header names columns; see solver/data/psi60-README.md).
// Throws InputError naming the file and line on malformed data.
EquilibriumSurfaces load_equilibrium_surfaces(const std::string& path);
// Half dihedral angles with a shipped table (files psi<angle>.csv in the data directory,
// SINTER_DATA_DIR or the compiled-in one), ascending.
std::vector<double> shipped_dihedral_angles();
// Path of the shipped table for psi_deg; InputError listing the shipped angles if none ships
// (no interpolation between angles: its error has not been measured).
std::string shipped_table_path(double psi_deg);
// The shipped table for the dihedral angle; cached per process and angle.
const EquilibriumSurfaces& shipped_equilibrium_surfaces(double psi_deg = 60);

// MODEL.md section 4: weight w(Z) with p(Z) = p6 + (p8 - p6) w(Z).
inline double z_blend_weight(double z) {
  if (z > 6) return (z - 6) / 2;
  const double z2 = z * z;
  return (z2 * z2 - 22 * z2 - 504) / 1200;
}

}  // namespace sinter
