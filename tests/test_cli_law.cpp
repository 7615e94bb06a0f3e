// `sinter law` prints the law the solver uses: at Z = 6 and 8 the shipped sc and bcc tables.
#include <sstream>
#include <vector>

#include "sinter/tables.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign::testing;

namespace {
struct LawRow {
  double z, s, porosity, weight, X, F;
  int out_of_range;
};
// The rows of `sinter law`'s CSV after its header (a malformed row fails the test).
std::vector<LawRow> law_rows(const std::string& out) {
  std::istringstream in(out);
  std::string line;
  std::getline(in, line);
  std::vector<LawRow> rows;
  while (std::getline(in, line)) {
    LawRow r{};
    EXPECT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%d", &r.z, &r.s, &r.porosity, &r.weight, &r.X, &r.F,
                          &r.out_of_range), 7) << line;
    rows.push_back(r);
  }
  return rows;
}
}  // namespace

TEST(CliLaw, PrintsTheShippedTablesAtZ6AndZ8AndTheBlendBetween) {
  TempDir t("law");
  const Result r = run_sinter({"law", "--z", "6,7,8", "--s-min", "1.85", "--s-max", "2.0", "--points", "4"}, t.path);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto& tables = sinter::shipped_equilibrium_surfaces();
  std::istringstream in(r.out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "z,s,porosity_bcc,weight,X,Fhat,out_of_range");
  int rows = 0;
  while (std::getline(in, line)) {
    double z, s, por, w, X, F;
    int oor;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf,%lf,%lf,%d", &z, &s, &por, &w, &X, &F, &oor), 7) << line;
    const auto p6 = tables.sc(s), p8 = tables.bcc(s);
    // Printed with 8 significant digits: 1e-7 relative. Z = 7 is the linear blend's midpoint.
    const double wz = z == 6 ? 0 : z == 7 ? 0.5 : 1;
    EXPECT_NEAR(X, p6.X + (p8.X - p6.X) * wz, 1e-7 * X) << line;
    EXPECT_NEAR(F, p6.Fhat + (p8.Fhat - p6.Fhat) * wz, 1e-7 * F) << line;
    EXPECT_NEAR(por, 1 - 3.14159265358979 * std::sqrt(3.0) / (s * s * s), 1e-6) << line;
    ++rows;
  }
  EXPECT_EQ(rows, 12);
}

// --extrapolation hold_force: below the bcc table's trusted end F̂ stays at its end value (8
// significant digits printed: 1e-7 relative) while the default's line rises; an unknown
// treatment is refused by name.
TEST(CliLaw, HoldForceHoldsTheBccForceBelowItsTrustedEnd) {
  TempDir t("law_hold");
  const double lo = sinter::shipped_equilibrium_surfaces().bcc.branches[0].lo();
  const double f_end = sinter::shipped_equilibrium_surfaces().bcc(lo).Fhat;
  auto fhat_at_16 = [&](const char* treatment) {
    const Result r = run_sinter({"law", "--z", "8", "--s-min", "1.6", "--s-max", "1.7", "--points", "2",
                                 "--extrapolation", treatment}, t.path);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    const std::vector<LawRow> rows = law_rows(r.out);
    EXPECT_EQ(rows.size(), 2u);
    EXPECT_EQ(rows.at(0).out_of_range, 1);
    return rows.at(0).F;
  };
  EXPECT_NEAR(fhat_at_16("hold_force"), f_end, 1e-7 * f_end);
  EXPECT_GT(fhat_at_16("linear"), 2 * f_end);
  const Result bad = run_sinter({"law", "--extrapolation", "hold"}, t.path);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("--extrapolation"), std::string::npos) << bad.err;
}

// --z-extrapolation-branch: at Z = 4 just below bcc's switch the default pulls (F̂ > 0), the
// version-5 law (switched) pushes (F̂ < 0: -1.28 and -1.00 at psi60); an unknown value is refused by name.
TEST(CliLaw, ZExtrapolationBranchKeepsTheLowZForcePulling) {
  TempDir t("law_zbranch");
  auto fhat = [&](const char* branch) {
    const Result r = run_sinter({"law", "--z", "4", "--s-min", "1.785", "--s-max", "1.795", "--points", "2",
                                 "--z-extrapolation-branch", branch}, t.path);
    EXPECT_EQ(r.exit_code, 0) << r.err;
    std::vector<double> f;
    for (const LawRow& row : law_rows(r.out)) f.push_back(row.F);
    EXPECT_EQ(f.size(), 2u);
    return f;
  };
  for (double F : fhat("open_pores")) EXPECT_GT(F, 1.5);
  for (double F : fhat("switched")) EXPECT_LT(F, -0.5);
  const Result bad = run_sinter({"law", "--z-extrapolation-branch", "open"}, t.path);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("z_extrapolation_branch"), std::string::npos) << bad.err;
}
