// Configuration files: binary and extended-XYZ round trips, refusal of corrupt input, atomic writes.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "sinter/configuration.hpp"
#include "support/errors.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace sinter;

namespace {

fs::path scratch(const std::string& name) {
  static const sinter::test::TempDir d("configuration_io");  // one per process, i.e. per test
  return d.path / name;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void spit(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary);
  out << bytes;
}

Configuration sample(int n, bool species) {
  std::mt19937_64 g(42);
  std::uniform_real_distribution<double> u(0, 1);
  Configuration c;
  c.box_m = 5.4e-6;
  for (int i = 0; i < n; ++i) {
    c.position_m.emplace_back(u(g) * c.box_m, u(g) * c.box_m, u(g) * c.box_m);
    c.radius_m.push_back(75e-9 * std::exp(0.3 * (u(g) - 0.5)));
    if (species) c.species.push_back(i % 3 ? "Al2O3" : "B");
  }
  c.meta["seed"] = "17";
  c.meta["note"] = "a value with spaces, \"quotes\" and a back\\slash";
  c.meta["z_histogram"] = "1,2,3";
  c.meta["empty"] = "";
  return c;
}

void expect_same(const Configuration& a, const Configuration& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.box_m, b.box_m);  // exact: both formats round-trip doubles exactly
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 3; ++k) EXPECT_EQ(a.position_m[i][k], b.position_m[i][k]) << "particle " << i;
    EXPECT_EQ(a.radius_m[i], b.radius_m[i]) << "particle " << i;
  }
  EXPECT_EQ(a.meta, b.meta);
}

template <class F>
std::string error_of(F&& f) {
  return sinter::test::input_error_of(std::forward<F>(f));
}

}  // namespace

TEST(ConfigurationIO, BinaryRoundTripIsBitwise) {
  const Configuration c = sample(300, true);
  const auto p = scratch("a.sinp");
  write_configuration(c, p.string());
  const Configuration r = read_configuration(p.string());
  expect_same(c, r);
  EXPECT_EQ(c.species, r.species);
  // Writing what was read gives the same bytes.
  const auto p2 = scratch("b.sinp");
  write_configuration(r, p2.string());
  EXPECT_EQ(slurp(p), slurp(p2));
}

TEST(ConfigurationIO, XyzRoundTripIsExact) {
  // The writer prints the shortest decimal text that reads back to the same double.
  const Configuration c = sample(300, true);
  const auto p = scratch("a.xyz");
  write_configuration(c, p.string());
  const Configuration r = read_configuration(p.string());
  expect_same(c, r);
  EXPECT_EQ(c.species, r.species);
  // OVITO's header: count, then the Lattice and Properties keys.
  std::istringstream in(slurp(p));
  std::string l1, l2;
  std::getline(in, l1);
  std::getline(in, l2);
  EXPECT_EQ(l1, "300");
  EXPECT_NE(l2.find("Lattice=\"5.4e-06 0 0 0 5.4e-06 0 0 0 5.4e-06\""), std::string::npos);
  EXPECT_NE(l2.find("Properties=species:S:1:pos:R:3:radius:R:1"), std::string::npos);
}

TEST(ConfigurationIO, FormatIsDetectedByContentNotName) {
  const Configuration c = sample(20, false);
  const auto p = scratch("c.sinp");
  write_configuration(c, p.string());
  const auto q = scratch("c.dat");
  fs::copy_file(p, q, fs::copy_options::overwrite_existing);
  expect_same(c, read_configuration(q.string()));
  const auto x = scratch("d.xyz");
  write_configuration(c, x.string());
  const auto y = scratch("d.txt");
  fs::copy_file(x, y, fs::copy_options::overwrite_existing);
  expect_same(c, read_configuration(y.string()));
}

TEST(ConfigurationIO, CorruptBinaryIsRefusedNamingTheFile) {
  const auto p = scratch("e.sinp");
  write_configuration(sample(50, false), p.string());
  std::string bytes = slurp(p);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] ^= 0x01;
  const auto q = scratch("flipped.sinp");
  spit(q, flipped);
  std::string err = error_of([&] { read_configuration(q.string()); });
  EXPECT_NE(err.find(q.string()), std::string::npos) << err;
  EXPECT_NE(err.find("checksum"), std::string::npos) << err;

  for (std::size_t cut : {bytes.size() - 1, bytes.size() - 40, std::size_t{30}, std::size_t{9}}) {
    const auto t = scratch("truncated.sinp");
    spit(t, bytes.substr(0, cut));
    err = error_of([&] { read_configuration(t.string()); });
    EXPECT_NE(err.find(t.string()), std::string::npos) << cut << ": " << err;
  }
}

TEST(ConfigurationIO, BadXyzIsRefusedNamingFileAndLine) {
  const auto p = scratch("f.xyz");
  write_configuration(sample(10, false), p.string());
  const std::string text = slurp(p);
  // Truncated: drop the last particle line.
  const auto t = scratch("truncated.xyz");
  spit(t, text.substr(0, text.rfind('\n', text.size() - 2) + 1));
  std::string err = error_of([&] { read_configuration(t.string()); });
  EXPECT_NE(err.find(t.string()), std::string::npos) << err;
  EXPECT_NE(err.find("truncated"), std::string::npos) << err;
  // A malformed number on particle line 4 (file line 6).
  std::string bad = text;
  std::size_t pos = 0;
  for (int k = 0; k < 5; ++k) pos = bad.find('\n', pos) + 1;
  bad.replace(bad.find(' ', pos) + 1, 3, "x.y");
  const auto b = scratch("bad.xyz");
  spit(b, bad);
  err = error_of([&] { read_configuration(b.string()); });
  EXPECT_NE(err.find("line 6"), std::string::npos) << err;
  // Not a configuration at all, and a missing file.
  const auto g = scratch("garbage.xyz");
  spit(g, "hello world\n");
  err = error_of([&] { read_configuration(g.string()); });
  EXPECT_NE(err.find("not a configuration"), std::string::npos) << err;
  err = error_of([&] { read_configuration(scratch("missing.sinp").string()); });
  EXPECT_NE(err.find("missing.sinp"), std::string::npos) << err;
  // A non-cubic lattice.
  std::string tri = text;
  tri.replace(tri.find("Lattice=\"") + 9, 7, "5.3e-06");
  const auto l = scratch("tri.xyz");
  spit(l, tri);
  err = error_of([&] { read_configuration(l.string()); });
  EXPECT_NE(err.find("cubic"), std::string::npos) << err;
}

TEST(ConfigurationIO, FailedWritesLeaveNothing) {
  const Configuration c = sample(10, false);
  const auto dir = scratch("atomic");
  fs::create_directories(dir);
  // Unknown extension and invalid configuration: refused before anything is written.
  EXPECT_THROW(write_configuration(c, (dir / "x.pdb").string()), InputError);
  Configuration bad = c;
  bad.radius_m[3] = -1;
  EXPECT_THROW(write_configuration(bad, (dir / "x.sinp").string()), InputError);
  EXPECT_THROW(write_configuration(c, (dir / "no_such_dir" / "x.sinp").string()), InputError);
  EXPECT_TRUE(fs::is_empty(dir));
  // A successful atomic write replaces the file and leaves no temporary behind.
  write_file_atomic((dir / "f.txt").string(), "one");
  write_file_atomic((dir / "f.txt").string(), "two");
  EXPECT_EQ(slurp(dir / "f.txt"), "two");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ConfigurationIO, DensityIsSolidVolumeOverBox) {
  Configuration c;
  c.box_m = 2;
  c.position_m = {Vec3(0.5, 0.5, 0.5), Vec3(1.5, 1.5, 1.5)};
  c.radius_m = {0.5, 0.25};
  // (4/3) pi (0.125 + 0.015625) / 8, to round-off
  EXPECT_NEAR(c.density(), 4.0 / 3.0 * kPi * 0.140625 / 8, 1e-15);
}
