// `sinter simulate`: a run from files writes the CSV; bad input gives a clear error and writes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "sinter/configuration.hpp"
#include "sinter/params.hpp"
#include "sinter/tables.hpp"
#include "support/lattices.hpp"
#include "support/one_contact_ode.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

namespace {

struct Result {
  int status;
  std::string err;
};

Result run(const std::string& args, const fs::path& dir) {
  const std::string errfile = (dir / "sim_stderr.txt").string();
  const std::string cmd = std::string(SINTER_BINARY) + " " + args + " 2>" + errfile;
  const int rc = std::system(cmd.c_str());
  std::ifstream in(errfile);
  std::stringstream ss;
  ss << in.rdbuf();
  return {rc, ss.str()};
}

class CliSimulate : public ::testing::Test {
 protected:
  void SetUp() override {
    sinter::write_configuration(sinter::test::sc_lattice(4, 75e-9, 2.0), (dir / "sc.sinp").string());
    std::ofstream(dir / "params.json") << R"({"stop": {"density": 0.6}, "output": {"every_density": 0.01}})";
  }
  Result run(const std::string& args) const { return ::run(args, dir); }
  const sinter::test::TempDir tmp{"cli_simulate"};
  const fs::path dir = tmp.path;
};

}  // namespace

TEST_F(CliSimulate, WritesSampledObservables) {
  const Result r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " +
                       (dir / "params.json").string() + " --out " + (dir / "out.csv").string());
  ASSERT_EQ(r.status, 0) << r.err;
  std::ifstream in(dir / "out.csv");
  std::string header, line;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("step,t_s,temperature_K,density,mean_z,", 0), 0u) << header;
  int rows = 0;
  double last_density = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::stringstream ss(line);
    std::string cell;
    for (int k = 0; k < 4; ++k) std::getline(ss, cell, ',');
    last_density = std::stod(cell);
  }
  EXPECT_GE(rows, 5);
  EXPECT_GE(last_density, 0.6);  // stopped at the requested density
  // The run report names the out-of-range classes (issue 17) after the totals.
  EXPECT_NE(r.err.find("out-of-table fraction "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("out-of-table by class (fractions of all law evaluations): held "), std::string::npos) << r.err;
}

TEST_F(CliSimulate, BadInputIsNamedAndWritesNothing) {
  const std::string out = (dir / "never.csv").string();
  Result r = run("simulate --packing " + (dir / "missing.sinp").string() + " --params " +
                 (dir / "params.json").string() + " --out " + out);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("missing.sinp"), std::string::npos) << r.err;

  std::ofstream(dir / "unknown.json") << R"({"stop": {"densty": 0.6}})";
  r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " + (dir / "unknown.json").string() +
          " --out " + out);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("densty"), std::string::npos) << r.err;

  std::ofstream(dir / "corrupt.sinp") << "not a packing";
  r = run("simulate --packing " + (dir / "corrupt.sinp").string() + " --params " +
          (dir / "params.json").string() + " --out " + out);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("corrupt.sinp"), std::string::npos) << r.err;

  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CliSimulate, FinalConfigurationIsTheStateAtTheStop) {
  const fs::path fc = dir / "final.xyz";
  const Result r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " +
                       (dir / "params.json").string() + " --out " + (dir / "out.csv").string() +
                       " --final-configuration " + fc.string());
  ASSERT_EQ(r.status, 0) << r.err;
  const sinter::Configuration green = sinter::read_configuration((dir / "sc.sinp").string());
  const sinter::Configuration last = sinter::read_configuration(fc.string());
  ASSERT_EQ(last.radius_m.size(), green.radius_m.size());
  EXPECT_EQ(last.radius_m, green.radius_m);  // same particles in the same order (radii never change)
  // The box shrank to the stop density: 0.6 reached, and the last step overshoots it by little
  // (the sc lattice starts at pi/6 = 0.524; an error-controlled step moves the density < 0.02).
  double solid = 0;
  for (double r_m : last.radius_m) solid += 4.0 / 3.0 * M_PI * r_m * r_m * r_m;
  const double density = solid / (last.box_m * last.box_m * last.box_m);
  EXPECT_GE(density, 0.6);
  EXPECT_LT(density, 0.62);
  // The CSV's last row is the same state.
  std::ifstream in(dir / "out.csv");
  std::string line, last_row;
  while (std::getline(in, line)) last_row = line;
  std::stringstream ss(last_row);
  std::string cell;
  for (int k = 0; k < 4; ++k) std::getline(ss, cell, ',');
  EXPECT_NEAR(std::stod(cell), density, 1e-9);  // CSV density is written with >= 10 digits
}

TEST_F(CliSimulate, FinalConfigurationWithABadNameIsRefusedBeforeTheRun) {
  const std::string out = (dir / "never.csv").string();
  Result r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " +
                 (dir / "params.json").string() + " --out " + out + " --final-configuration " +
                 (dir / "final.txt").string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("--final-configuration"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(".sinp or .xyz"), std::string::npos) << r.err;
  r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " + (dir / "params.json").string() +
          " --out " + out + " --final-configuration " + (dir / "no-such-dir" / "final.sinp").string());
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("directory does not exist"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(dir / "final.txt"));
}

TEST_F(CliSimulate, EachShippedDihedralAngleRunsOnItsOwnTable) {
  // The sc lattice of SetUp (s0 = 2, R = 75 nm) to density 0.65 at 45, 60 and 75 degrees: the CSV's
  // s(t) follows the one-contact ODE integrated with that angle's table (MODEL.md section 10) and
  // misses the ODE of the neighbouring angle's table by more than the tolerance, so the run read its
  // own table. An angle between the shipped ones is refused, listing them, and writes nothing.
  // Error-controlled steps (3e-4 per step): own table measured <= 7.5e-5, the neighbouring
  // angle's table 3e-3 to 1e-2.
  const double R = 75e-9, tol = 1e-3;
  const std::vector<double> angles{45, 60, 75};
  for (std::size_t a = 0; a < angles.size(); ++a) {
    const double psi = angles[a], other = angles[a == 1 ? 0 : 1];
    const std::string tag = "psi" + std::to_string(static_cast<int>(psi));
    std::ofstream(dir / (tag + ".json")) << "{\"stop\": {\"density\": 0.65}, \"output\": {\"every_density\": 0.01}, "
                                         << "\"material\": {\"dihedral_psi_deg\": " << psi << "}}";
    const fs::path out = dir / (tag + ".csv");
    const Result r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " +
                         (dir / (tag + ".json")).string() + " --out " + out.string());
    ASSERT_EQ(r.status, 0) << tag << ": " << r.err;
    std::ifstream in(out);
    std::string line;
    std::getline(in, line);
    std::vector<double> times, s_sim;
    while (std::getline(in, line)) {
      std::stringstream ss(line);
      std::string cell;
      std::getline(ss, cell, ',');  // step
      std::getline(ss, cell, ',');
      const double t = std::stod(cell);
      std::getline(ss, cell, ',');  // temperature
      std::getline(ss, cell, ',');
      const double density = std::stod(cell);
      if (t <= 0) continue;
      times.push_back(t);
      s_sim.push_back(std::cbrt(4 * M_PI / (3 * density)));  // sc: density = (4 pi / 3) / s^3
    }
    ASSERT_GE(times.size(), 5u) << tag;
    auto worst_against = [&](double table_psi) {
      sinter::SimulationParams p;
      const auto s_ode = sinter::test::integrate_one_contact(p, sinter::shipped_equilibrium_surfaces(table_psi).sc,
                                                             2.0, R, times, 0.05);
      double worst = 0;
      for (std::size_t k = 0; k < times.size(); ++k) worst = std::max(worst, std::abs(s_sim[k] / s_ode[k] - 1));
      return worst;
    };
    const double own = worst_against(psi), neighbour = worst_against(other);
    EXPECT_LT(own, tol) << tag;
    EXPECT_GT(neighbour, tol) << tag << " against the table of " << other;
    std::printf("%s: %zu samples, worst relative error in s against the ODE of its table %.3g, of %g degrees %.3g\n",
                tag.c_str(), times.size(), own, other, neighbour);
  }
  std::ofstream(dir / "psi50.json") << R"({"stop": {"density": 0.6}, "material": {"dihedral_psi_deg": 50}})";
  const std::string never = (dir / "psi50.csv").string();
  const Result r = run("simulate --packing " + (dir / "sc.sinp").string() + " --params " +
                       (dir / "psi50.json").string() + " --out " + never);
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.err.find("material.dihedral_psi_deg = 50"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("shipped: 45, 60, 75 degrees"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(never));
}
