// `sinter simulate`: a run from files writes the CSV; bad input gives a clear error and writes nothing.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sinter/configuration.hpp"
#include "support/lattices.hpp"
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
