// `sinter law` prints the law the solver uses: at Z = 6 and 8 the shipped sc and bcc tables.
#include <sstream>

#include "sinter/tables.hpp"
#include "test_campaign_util.hpp"

using namespace sinter::campaign::testing;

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
