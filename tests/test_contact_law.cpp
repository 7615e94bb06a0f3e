// The contact law as a value type: Z blending (MODEL.md section 4), the table treatment (knots,
// jump, extrapolation, out-of-range flag), size mappings and tangential laws.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "sinter/contact_law.hpp"
#include "sinter/tables.hpp"
#include "support/bcc_closed_table.hpp"
#include "support/temp_dir.hpp"

using namespace sinter;

TEST(ZBlending, HandValues) {
  // p(Z) = p6 + (p8 - p6) w(Z): w(6) = 0, w(8) = 1, w(10) = 2 (linear), w(4) = -1/2 (quartic).
  EXPECT_DOUBLE_EQ(z_blend_weight(6), 0.0);
  EXPECT_DOUBLE_EQ(z_blend_weight(8), 1.0);
  EXPECT_DOUBLE_EQ(z_blend_weight(10), 2.0);
  EXPECT_DOUBLE_EQ(z_blend_weight(4), -0.5);
  // With p6 = 1, p8 = 3: p(4) = 3 p6/2 - p8/2 = 0, p(10) = 5.
  auto p = [](double z) { return 1 + (3 - 1) * z_blend_weight(z); };
  EXPECT_DOUBLE_EQ(p(4), 0.0);
  EXPECT_DOUBLE_EQ(p(10), 5.0);
  // Slope continuity at 6: one-sided difference quotients agree to 1e-6 (h = 1e-6, O(h) error).
  const double h = 1e-6;
  EXPECT_NEAR((z_blend_weight(6) - z_blend_weight(6 - h)) / h, 0.5, 1e-5);
  EXPECT_NEAR((z_blend_weight(6 + h) - z_blend_weight(6)) / h, 0.5, 1e-9);  // round-off of the quotient
  // Z = 5 by hand: (625 - 550 - 504) / 1200.
  EXPECT_DOUBLE_EQ(z_blend_weight(5), -429.0 / 1200.0);
}

namespace {
struct Row {
  std::string lattice, branch;
  double s, X, F;
  int trusted;
};
std::vector<Row> read_rows() {
  std::ifstream in(std::string(SINTER_DATA_DIR) + "/psi60.csv");
  std::string line;
  std::getline(in, line);
  std::vector<Row> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::vector<std::string> f;
    std::string cell;
    while (std::getline(ss, cell, ',')) f.push_back(cell);
    rows.push_back({f[0], f[4], std::stod(f[3]), std::stod(f[5]), std::stod(f[6]), std::stoi(f[10])});
  }
  return rows;
}
}  // namespace

TEST(EquilibriumTables, InterpolantPassesThroughTrustedRows) {
  const auto& t = shipped_equilibrium_surfaces();
  int checked = 0;
  for (const Row& r : read_rows()) {
    if (!r.trusted) continue;
    // Each row on its own branch (bcc's metastable rows past the switch too), in range.
    const SurfaceTable& lattice = (r.lattice == "sc") ? t.sc : t.bcc;
    const SurfacePoint p = lattice.branches[r.branch == "closed_pores" ? 0 : 1](r.s);
    EXPECT_FALSE(lattice(r.s).out_of_range) << r.lattice << " s = " << r.s;
    // Resampled spline: knots reproduced to 1e-9 relative (grid 1e-4, cubic Hermite).
    EXPECT_NEAR(p.X, r.X, 1e-9 * r.X) << r.lattice << " s = " << r.s;
    EXPECT_NEAR(p.Fhat, r.F, 1e-9 * r.F) << r.lattice << " s = " << r.s;
    EXPECT_FALSE(p.out_of_range);
    ++checked;
  }
  EXPECT_EQ(checked, 78);  // trusted rows in psi60.csv
}

TEST(EquilibriumTables, ScSwitchIsSpreadBetweenItsBranchRowsAndTheGapIsFlagged) {
  const auto& t = shipped_equilibrium_surfaces();
  // Between the last closed- and the first open-pore row of the data, trusted or not.
  EXPECT_EQ(t.sc.switch_lo, 1.71);
  EXPECT_EQ(t.sc.switch_hi, 1.72);
  EXPECT_NEAR(t.sc.s_jump(), 1.715, 1e-12);
  // model.branch_switch = jump: the physical jump the data README states, "from about 3.45 to
  // about 4.98" (within 3 %), at s_jump.
  const SurfacePoint below = t.sc.at(t.sc.s_jump() - 1e-9, false), above = t.sc.at(t.sc.s_jump(), false);
  EXPECT_NEAR(below.Fhat, 4.98, 0.03 * 4.98);
  EXPECT_NEAR(above.Fhat, 3.45, 0.03 * 3.45);
  EXPECT_TRUE(below.out_of_range);
  EXPECT_TRUE(above.out_of_range);
  // The ramp (default): each branch's own value at the interval's ends, their mean at its
  // middle, continuous in between (to rounding), flagged inside.
  const SurfaceBranch &closed = t.sc.branches[0], &open = t.sc.branches[1];
  EXPECT_EQ(t.sc(1.71).Fhat, closed(1.71).Fhat);
  EXPECT_FALSE(t.sc(1.71).out_of_range);  // the closed branch's trusted end
  EXPECT_NEAR(t.sc(1.72).Fhat, open(1.72).Fhat, 1e-12);
  EXPECT_NEAR(t.sc(1.715).Fhat, 0.5 * (closed(1.715).Fhat + open(1.715).Fhat), 1e-12);
  EXPECT_NEAR(t.sc(1.715).X, 0.5 * (closed(1.715).X + open(1.715).X), 1e-12);
  for (double s : {1.71, 1.7125, 1.715, 1.72}) {
    EXPECT_NEAR(t.sc(s + 1e-9).Fhat, t.sc(s - 1e-9).Fhat, 1e-5) << s;  // slope -156 in the ramp
    if (s > 1.71) {
      EXPECT_TRUE(t.sc(s).out_of_range) << s;
    }
  }
  EXPECT_FALSE(t.sc(1.745).out_of_range);
  // bcc: closed pores trusted on [1.78, 1.81], open pores from 1.80, the closed state the
  // equilibrium up to 1.805 and the open one from 1.81 by their energies, so the switch is spread
  // over [1.805, 1.81] where both are data (psi60-README.md); below 1.78 is extrapolated.
  EXPECT_NEAR(t.bcc.s_jump(), 1.8075, 1e-12);
  EXPECT_EQ(t.bcc.switch_lo, 1.805);
  EXPECT_EQ(t.bcc.switch_hi, 1.81);
  for (double s : {1.79, 1.80, 1.805, 1.8075, 1.81, 1.815}) EXPECT_FALSE(t.bcc(s).out_of_range) << s;
  EXPECT_TRUE(t.bcc(1.775).out_of_range);
  EXPECT_GT(t.bcc.at(t.bcc.s_jump() - 1e-9, false).Fhat, 2 * t.bcc.at(t.bcc.s_jump(), false).Fhat);  // closed 9.2, open 3.9
  EXPECT_EQ(t.bcc(1.805).Fhat, t.bcc.branches[0](1.805).Fhat);
  EXPECT_NEAR(t.bcc(1.81).Fhat, t.bcc.branches[1](1.81).Fhat, 1e-12);
  EXPECT_TRUE(t.sc(2.05).out_of_range);
}

TEST(EquilibriumTables, BccClosedPoreBranchIsSwitchedLikeSc) {
  const sinter::test::TempDir tmp;
  const EquilibriumSurfaces t = load_equilibrium_surfaces(sinter::test::table_with_bcc_closed_rows(tmp));
  ASSERT_EQ(t.bcc.branches.size(), 2u);
  EXPECT_NEAR(t.bcc.s_jump(), sinter::test::kBccClosedJump, 1e-12);  // last closed row, first bcc row
  for (const auto& r : sinter::test::kBccClosedRows) {  // knots to 1e-9, as the shipped rows
    EXPECT_NEAR(t.bcc(r.s).X, r.X, 1e-9 * r.X);
    EXPECT_NEAR(t.bcc(r.s).Fhat, r.F, 1e-9 * r.F);
    EXPECT_FALSE(t.bcc(r.s).out_of_range);
  }
  const SurfaceBranch& closed = t.bcc.branches[0];
  const double jump = t.bcc.s_jump();
  // As a jump, each side reads its own branch, extrapolated and flagged in the gap; as the ramp,
  // the branches meet across the interval between their rows.
  EXPECT_EQ(t.bcc.at(jump - 1e-9, false).Fhat, closed(jump - 1e-9).Fhat);
  EXPECT_TRUE(t.bcc.at(jump - 1e-9, false).out_of_range);
  EXPECT_EQ(t.bcc.at(jump, false).Fhat, t.bcc.branches[1](jump).Fhat);
  EXPECT_TRUE(t.bcc.at(jump, false).out_of_range);
  EXPECT_EQ(t.bcc(t.bcc.switch_lo).Fhat, closed(t.bcc.switch_lo).Fhat);
  EXPECT_NEAR(t.bcc(t.bcc.switch_hi).Fhat, t.bcc.branches[1](t.bcc.switch_hi).Fhat, 1e-12);
  EXPECT_NEAR(t.bcc(jump).Fhat, 0.5 * (closed(jump).Fhat + t.bcc.branches[1](jump).Fhat), 1e-12);
  EXPECT_TRUE(t.bcc(jump).out_of_range);
  EXPECT_EQ(t.bcc(1.85).Fhat, shipped_equilibrium_surfaces().bcc(1.85).Fhat);  // open branch unchanged
  // The law reads the branch at s: constant Z = 8 is bcc alone.
  ModelOptions o;
  o.variant = ModelVariant::constant_z8;
  const ContactLaw law = ContactLaw::at(Material{}, o, t, 1500, 8);
  const double R = 75e-9;
  const double f_knot = Material{}.surface_energy_J_m2 * R * 11.2;
  EXPECT_NEAR(law.evaluate(R, R, 1.775 * R, 8, 8).sintering_force_N, f_knot, 1e-9 * f_knot);
  EXPECT_FALSE(law.evaluate(R, R, 1.775 * R, 8, 8).out_of_range);
  // Overlapping branches are refused: a closed row above the first open trusted row.
  std::ofstream(tmp.file("psi60-bcc-closed.csv"), std::ios::app) << "bcc,8,60.0,1.81,closed_pores,0.5,9,,,,1,,\n";
  try {
    load_equilibrium_surfaces(tmp.file("psi60-bcc-closed.csv"));
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bcc branches overlap"), std::string::npos) << e.what();
  }
}

namespace {
// The shipped sc rows and made-up bcc rows (s, branch, F, energy_grain; X = 0.5, trusted) whose
// branches overlap: a table of metastable states past the switch.
struct OverlapRow {
  double s;
  const char* branch;
  double F;
  const char* energy;
};
std::string overlapping_bcc_table(const sinter::test::TempDir& dir, std::initializer_list<OverlapRow> bcc) {
  std::ostringstream text;
  text << "lattice,Z,psi_deg,s,branch,X,Fhat,trusted,energy_grain\n";
  for (const Row& r : read_rows())
    if (r.lattice == "sc") text << "sc,6,60.0," << r.s << "," << r.branch << "," << r.X << "," << r.F << "," << r.trusted << ",\n";
  for (const auto& r : bcc) text << "bcc,8,60.0," << r.s << "," << r.branch << ",0.5," << r.F << ",1," << r.energy << "\n";
  const std::string path = dir.file("overlap.csv");
  std::ofstream(path) << text.str();
  return path;
}
}  // namespace

TEST(EquilibriumTables, OverlappingBranchesSwitchWhereTheirEnergiesCross) {
  const sinter::test::TempDir tmp;
  // Closed rows to 1.81, open rows from 1.80: the closed state is lower at 1.80 and 1.805, the
  // open state at 1.81, so the switch is spread over [1.805, 1.81], where both branches are data.
  const EquilibriumSurfaces t = load_equilibrium_surfaces(overlapping_bcc_table(
      tmp, {{1.79, "closed_pores", 10.2, "8.66"}, {1.795, "closed_pores", 9.85, "8.86"},
            {1.80, "closed_pores", 9.56, "9.06"}, {1.805, "closed_pores", 9.32, "9.25"},
            {1.81, "closed_pores", 9.12, "9.43"}, {1.80, "open_pores", 4.10, "9.23"},
            {1.805, "open_pores", 3.93, "9.31"}, {1.81, "open_pores", 3.78, "9.38"},
            {1.82, "open_pores", 3.52, ""}, {1.83, "open_pores", 3.32, ""}}));
  EXPECT_EQ(t.bcc.switch_lo, 1.805);
  EXPECT_EQ(t.bcc.switch_hi, 1.81);
  const SurfaceBranch &closed = t.bcc.branches[0], &open = t.bcc.branches[1];
  EXPECT_EQ(closed.hi(), 1.81);  // each branch keeps its metastable rows
  EXPECT_EQ(open.lo(), 1.80);
  // The ramp: the closed branch's knot at 1.805, the open one's at 1.81 (knots to 1e-9 relative,
  // as the shipped rows), their mean between (to rounding), and nothing read outside a branch's rows.
  EXPECT_NEAR(t.bcc(1.805).Fhat, 9.32, 1e-9 * 9.32);
  EXPECT_NEAR(t.bcc(1.81).Fhat, 3.78, 1e-9 * 3.78);
  EXPECT_NEAR(t.bcc(1.8075).Fhat, 0.5 * (closed(1.8075).Fhat + open(1.8075).Fhat), 1e-12);
  for (double s : {1.80, 1.805, 1.806, 1.8075, 1.809, 1.81, 1.815}) EXPECT_FALSE(t.bcc(s).out_of_range) << s;
  EXPECT_NEAR(t.bcc.at(1.8, false).Fhat, 9.56, 1e-9 * 9.56);  // as a jump: closed below 1.8075
  EXPECT_NEAR(t.bcc.at(1.81, false).Fhat, 3.78, 1e-9 * 3.78);

  // Refused: common rows without both energies, and energies that cross more than once.
  auto refused = [&](std::initializer_list<OverlapRow> rows, const std::string& what) {
    try {
      load_equilibrium_surfaces(overlapping_bcc_table(tmp, rows));
      ADD_FAILURE() << "no error for " << what;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("overlap.csv"), std::string::npos) << e.what();
    }
  };
  refused({{1.79, "closed_pores", 10.2, "8.66"}, {1.80, "closed_pores", 9.56, "9.06"},
           {1.81, "closed_pores", 9.12, "9.43"}, {1.80, "open_pores", 4.10, ""},
           {1.81, "open_pores", 3.78, "9.38"}, {1.82, "open_pores", 3.52, ""}},
          "bcc branches overlap at s = 1.8 without energy_grain");
  refused({{1.79, "closed_pores", 10.2, "8.66"}, {1.80, "closed_pores", 9.56, "9.30"},
           {1.81, "closed_pores", 9.12, "9.30"}, {1.80, "open_pores", 4.10, "9.23"},
           {1.81, "open_pores", 3.78, "9.38"}, {1.82, "open_pores", 3.52, ""}},
          "energies do not cross once (closed-pore equilibrium up to s = 1.81, open-pore from s = 1.8)");
}

TEST(EquilibriumTables, LinearExtrapolationBeyondTheEnds) {
  const auto& t = shipped_equilibrium_surfaces();
  // Beyond the last knot the value continues with the end slope: second differences vanish.
  const double a = t.bcc(2.07).Fhat, b = t.bcc(2.08).Fhat, c = t.bcc(2.09).Fhat;
  EXPECT_NEAR(a - 2 * b + c, 0.0, 1e-12);
  EXPECT_NEAR(t.bcc(2.06 + 1e-9).Fhat, t.bcc(2.06).Fhat, 1e-8);  // continuous at the end
}

TEST(EquilibriumTables, ExtrapolationBelowTheTablesIsHeldBelowS15) {
  const auto& t = shipped_equilibrium_surfaces();
  // Linear between the low end and kHoldBelowS (second differences vanish, 1e-12)...
  const double a = t.bcc(1.60).X, b = t.bcc(1.65).X, c = t.bcc(1.70).X;
  EXPECT_NEAR(a - 2 * b + c, 0.0, 1e-12);
  // ... then constant (bitwise: the same extrapolation at the same point), still flagged. Before,
  // the straight line went on: a sphere sunk into a bigger one (s < 0) got a neck of ~0 and a
  // normal viscosity 1e-9 of the mean (paper-small setup 2, Z0 = 6, stalled at density 0.827).
  for (const SurfaceTable* tab : {&t.sc, &t.bcc})
    for (double s : {1.4, 0.5, -0.3}) {
      EXPECT_EQ((*tab)(s).X, (*tab)(kHoldBelowS).X) << "s " << s;
      EXPECT_EQ((*tab)(s).Fhat, (*tab)(kHoldBelowS).Fhat) << "s " << s;
      EXPECT_TRUE((*tab)(s).out_of_range);
    }
  // At a large blend weight (pair Z = 17.5: w = 5.75) the neck stays finite: X(1.5) > 0.5 (table).
  const ContactLaw law = ContactLaw::at(Material{}, ModelOptions{}, t, 1500, 8);
  const ContactCoefficients deep = law.evaluate(75e-9, 75e-9, 7.5e-9, 17, 18);  // s = 0.1
  EXPECT_NEAR(deep.s, 0.1, 1e-12);
  EXPECT_GT(deep.neck_ratio, 0.5);
}

TEST(EquilibriumTables, MalformedFileIsRefusedWithItsName) {
  const sinter::test::TempDir tmp;
  const std::string path = tmp.file("bad_table.csv");
  std::ofstream(path) << "lattice,Z,psi_deg,s,branch,X,Fhat,trusted\nsc,6,60,abc,open_pores,0.4,1.7,1\n";
  try {
    load_equilibrium_surfaces(path);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad_table.csv:2"), std::string::npos) << e.what();
  }
}

TEST(ContactLaw, EqualSpheresAtZ6UseTheScTableExactly) {
  Material m;
  ModelOptions o;
  const auto& t = shipped_equilibrium_surfaces();
  const ContactLaw law = ContactLaw::at(m, o, t, 1500, 6);
  const double R = 75e-9, s = 1.9;
  const ContactCoefficients c = law.evaluate(R, R, s * R, 6, 6);
  EXPECT_DOUBLE_EQ(c.s, s);
  EXPECT_DOUBLE_EQ(c.neck_ratio, t.sc(s).X);
  EXPECT_DOUBLE_EQ(c.sintering_force_N, m.surface_energy_J_m2 * R * t.sc(s).Fhat);
  const double kin = kBoltzmann * 1500 / (m.atomic_volume_m3 * grain_boundary_diffusivity(m, 1500));
  EXPECT_NEAR(c.eta_n, kPi * std::pow(c.neck_radius_m, 4) * kin / 8, 1e-14 * c.eta_n);
  EXPECT_NEAR(c.eta_t, m.tangential_viscosity_mu * kPi * std::pow(c.neck_radius_m, 2) * R * R * kin / 8,
              1e-14 * c.eta_t);
}

TEST(ContactLaw, VariantsAndOptions) {
  Material m;
  const auto& t = shipped_equilibrium_surfaces();
  const double R = 75e-9;
  ModelOptions o;
  o.variant = ModelVariant::constant_z8;
  EXPECT_DOUBLE_EQ(ContactLaw::at(m, o, t, 1500, 4).evaluate(R, R, 1.9 * R, 3, 5).z, 8.0);
  o = ModelOptions{};
  EXPECT_DOUBLE_EQ(ContactLaw::at(m, o, t, 1500, 4).evaluate(R, R, 1.9 * R, 3, 6).z, 4.5);
  o.contact_z = ContactZ::global_mean;
  EXPECT_DOUBLE_EQ(ContactLaw::at(m, o, t, 1500, 5.25).evaluate(R, R, 1.9 * R, 3, 6).z, 5.25);
  // Size mappings for a 2:1 pair touching: overlap gives s = 2, paper_literal (ri+rj)^2/(2 ri rj) = 2.25.
  o = ModelOptions{};
  EXPECT_DOUBLE_EQ(ContactLaw::at(m, o, t, 1500, 6).evaluate(2 * R, R, 3 * R, 6, 6).s, 2.0);
  o.size_mapping = SizeMapping::paper_literal;
  EXPECT_DOUBLE_EQ(ContactLaw::at(m, o, t, 1500, 6).evaluate(2 * R, R, 3 * R, 6, 6).s, 2.25);
  // scaled_normal tangential law: eta_t = mu eta_n.
  o = ModelOptions{};
  o.tangential_law = TangentialLaw::scaled_normal;
  const auto c = ContactLaw::at(m, o, t, 1500, 6).evaluate(R, R, 1.9 * R, 6, 6);
  EXPECT_DOUBLE_EQ(c.eta_t, m.tangential_viscosity_mu * c.eta_n);
  // Out-of-range flag only from tables with a nonzero weight: Z = 6 ignores bcc at s = 1.75.
  o = ModelOptions{};
  const ContactLaw law = ContactLaw::at(m, o, t, 1500, 6);
  EXPECT_FALSE(law.evaluate(R, R, 1.75 * R, 6, 6).out_of_range);
  EXPECT_TRUE(law.evaluate(R, R, 1.75 * R, 7, 7).out_of_range);
}

// model.table_extrapolation = hold_force: outside a branch's trusted range Fhat stays at its
// value at the trusted end and X goes on linearly; inside, the law is bitwise the default's.
TEST(ContactLaw, HoldForceKeepsTheEndForceAndTheLinearNeck) {
  Material m;
  const auto& t = shipped_equilibrium_surfaces();
  ModelOptions o;
  o.variant = ModelVariant::constant_z8;  // bcc alone (weight 1)
  const ContactLaw linear = ContactLaw::at(m, o, t, 1500, 8);
  o.table_extrapolation = TableExtrapolation::hold_force;
  const ContactLaw hold = ContactLaw::at(m, o, t, 1500, 8);
  const double R = 75e-9, lo = t.bcc.branches.front().lo(), hi = t.bcc.branches.back().hi();
  auto fhat = [&](const ContactLaw& law, double s) {
    return law.evaluate(R, R, s * R, 8, 8).sintering_force_N / (m.surface_energy_J_m2 * R);
  };
  for (double s : {lo, 1.79, 1.9, 2.0, hi}) {
    EXPECT_EQ(fhat(hold, s), fhat(linear, s)) << "s " << s;
    EXPECT_EQ(hold.evaluate(R, R, s * R, 8, 8).neck_ratio, linear.evaluate(R, R, s * R, 8, 8).neck_ratio);
  }
  for (double s : {1.77, 1.7, 1.6, 1.2}) {
    const auto c = hold.evaluate(R, R, s * R, 8, 8);
    EXPECT_NEAR(fhat(hold, s), fhat(linear, lo), 1e-12 * fhat(linear, lo)) << "s " << s;
    EXPECT_EQ(c.neck_ratio, linear.evaluate(R, R, s * R, 8, 8).neck_ratio) << "s " << s;
    EXPECT_TRUE(c.out_of_range);
  }
  EXPECT_GT(fhat(linear, 1.7), 1.5 * fhat(hold, 1.7));  // the default's steep rise (20.8 against 11.2)
  EXPECT_NEAR(fhat(hold, 2.1), fhat(linear, hi), 1e-12 * fhat(linear, hi));
}

// model.z_extrapolation_branch: for Z outside [6, 8] the lattice at negative weight is read on
// its open-pore branch (default), or switched to its closed branch like the other (switched, the
// law before model version 6). Between Z = 6 and 8 the two agree bit for bit.
TEST(ContactLaw, NegativelyWeightedLatticeIsReadOnItsOpenBranch) {
  Material m;
  const auto& t = shipped_equilibrium_surfaces();
  ModelOptions o;
  const ContactLaw open = ContactLaw::at(m, o, t, 1500, 6);
  o.z_extrapolation_branch = ZExtrapolationBranch::switched;
  const ContactLaw switched = ContactLaw::at(m, o, t, 1500, 6);
  const double R = 75e-9;
  auto fhat = [&](const ContactLaw& law, double s, double z) {
    return law.evaluate(R, R, s * R, z, z).sintering_force_N / (m.surface_energy_J_m2 * R);
  };
  const SurfaceBranch &sc_open = t.sc.branches[1], &bcc_open = t.bcc.branches[1];
  // Z = 4 (w = -1/2) at s = 1.79, inside bcc's closed branch: bcc enters on its open branch,
  // extended below its data (so flagged); the old law reads bcc's closed branch there (trusted).
  EXPECT_NEAR(fhat(open, 1.79, 4), 1.5 * t.sc(1.79).Fhat - 0.5 * bcc_open(1.79).Fhat, 1e-12);
  EXPECT_NEAR(fhat(switched, 1.79, 4), 1.5 * t.sc(1.79).Fhat - 0.5 * t.bcc(1.79).Fhat, 1e-12);
  EXPECT_TRUE(open.evaluate(R, R, 1.79 * R, 4, 4).out_of_range);
  EXPECT_FALSE(switched.evaluate(R, R, 1.79 * R, 4, 4).out_of_range);
  EXPECT_LT(fhat(switched, 1.79, 4), 0);  // the repulsion this option removes (-1.12 at psi60)
  // Z = 10 (w = 2) at s = 1.70, below sc's switch: sc enters on its open branch.
  EXPECT_NEAR(fhat(open, 1.70, 10), 2 * t.bcc(1.70).Fhat - sc_open(1.70).Fhat, 1e-11);
  EXPECT_NEAR(fhat(switched, 1.70, 10), 2 * t.bcc(1.70).Fhat - t.sc(1.70).Fhat, 1e-11);
  // Inside [6, 8] and above both switches the two laws are one.
  for (double z : {6.0, 7.0, 8.0})
    for (double s : {1.70, 1.75, 1.805, 1.9}) EXPECT_EQ(fhat(open, s, z), fhat(switched, s, z)) << z << " " << s;
  for (double z : {4.0, 10.0}) EXPECT_EQ(fhat(open, 1.9, z), fhat(switched, 1.9, z)) << z;
  // The sintering force pulls (Fhat > 0) at every Z <= 6 and s the law reads above its hold
  // point, on the shipped psi60 table, and on psi75's, whose bcc has a closed branch too.
  auto pulls_everywhere = [&](const ContactLaw& law, const char* table) {
    for (double z = 1; z <= 6; z += 0.5)
      for (double s = 1.5; s <= 2.06; s += 0.001) ASSERT_GT(fhat(law, s, z), 0) << table << " Z " << z << " s " << s;
  };
  pulls_everywhere(open, "psi60");
  ASSERT_EQ(shipped_equilibrium_surfaces(75).bcc.branches.size(), 2u);
  pulls_everywhere(ContactLaw::at(m, ModelOptions{}, shipped_equilibrium_surfaces(75), 1500, 6), "psi75");
}

TEST(Tables, ShippedAnglesAreTheFilesAndOthersAreRefusedByName) {
  const auto angles = shipped_dihedral_angles();
  EXPECT_EQ(angles, (std::vector<double>{45, 60, 75}));  // solver/data/psi45.csv, psi60.csv, psi75.csv
  for (double psi : angles) EXPECT_EQ(shipped_equilibrium_surfaces(psi).psi_deg, psi);
  try {
    shipped_table_path(52.5);
    FAIL() << "52.5 degrees has no table";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("material.dihedral_psi_deg = 52.5"), std::string::npos) << msg;
    EXPECT_NE(msg.find("shipped: 45, 60, 75 degrees"), std::string::npos) << msg;
  }
  EXPECT_THROW(shipped_equilibrium_surfaces(52.5), InputError);
}
