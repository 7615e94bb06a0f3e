// Green-packing generator: targets met, exact contact statistics, determinism, size statistics,
// unreachable targets refused, and the `sinter pack` command line.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sinter/configuration.hpp"
#include "sinter/packing_generator.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;
using namespace sinter;

namespace {

struct Brute {
  std::vector<long> histogram;
  double mean_z = 0;
  double max_overlap_fraction = 0;
};

// O(N^2) reference for the contact statistics (minimum image over all pairs).
Brute brute_force(const Configuration& c, double eta) {
  const std::size_t n = c.size();
  std::vector<int> z(n, 0);
  Brute b;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j) {
      const double r = minimum_image(c.position_m[j] - c.position_m[i], c.box_m).norm();
      const double rs = c.radius_m[i] + c.radius_m[j];
      if (r < eta * rs) ++z[i], ++z[j];
      if (r < rs) b.max_overlap_fraction = std::max(b.max_overlap_fraction, (rs - r) / std::min(c.radius_m[i], c.radius_m[j]));
    }
  int zmax = 0;
  long total = 0;
  for (int v : z) zmax = std::max(zmax, v), total += v;
  b.histogram.assign(zmax + 1, 0);
  for (int v : z) ++b.histogram[v];
  b.mean_z = static_cast<double>(total) / n;
  return b;
}

PackingParams small(long n, double density, double z0, SizeDistribution d = SizeDistribution::mono) {
  PackingParams p;
  p.n_particles = n;
  p.density = density;
  p.target_z = z0;
  p.distribution = d;
  p.seed = 7;
  return p;
}

void expect_meets_targets(const PackingParams& p, const Configuration& c) {
  const Brute b = brute_force(c, p.contact_eta);
  EXPECT_EQ(c.size(), static_cast<std::size_t>(p.n_particles));
  EXPECT_NEAR(c.density(), p.density, 0.002);       // acceptance: density +- 0.002
  EXPECT_NEAR(b.mean_z, p.target_z, 0.05);          // acceptance: mean Z +- 0.05
  EXPECT_LT(b.max_overlap_fraction, 0.005);         // acceptance: overlap < 0.5 % of the smaller radius
  // The recorded statistics are those of the saved positions.
  EXPECT_NEAR(std::stod(c.meta.at("mean_z")), b.mean_z, 1e-9);
  EXPECT_NEAR(std::stod(c.meta.at("density")), c.density(), 1e-9);
}

std::string without_timings_bytes(Configuration c, const std::string& name) {
  for (auto it = c.meta.begin(); it != c.meta.end();)
    it = it->first.rfind("time_s.", 0) == 0 ? c.meta.erase(it) : std::next(it);
  const sinter::test::TempDir tmp("bytes");
  const fs::path p = tmp.path / (name + ".sinp");
  write_configuration(c, p.string());
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  fs::remove(p);
  return ss.str();
}

}  // namespace

TEST(Packing, MonoLooseAtZ4MeetsTargets) {
  const auto p = small(800, 0.556, 4);
  expect_meets_targets(p, generate_packing(p));
}

TEST(Packing, MonoLooseAtZ6MeetsTargets) {
  const auto p = small(800, 0.556, 6);
  expect_meets_targets(p, generate_packing(p));
}

TEST(Packing, LognormalAtZ5MeetsTargets) {
  const auto p = small(800, 0.565, 5, SizeDistribution::lognormal);
  const Configuration c = generate_packing(p);
  expect_meets_targets(p, c);
  // The radii are the drawn ones (the box followed from them).
  auto r = draw_radii_m(p);
  auto got = c.radius_m;
  std::sort(r.begin(), r.end());
  std::sort(got.begin(), got.end());
  EXPECT_EQ(r, got);
}

TEST(Packing, LognormalDenseAtZ4MeetsTargets) {
  const auto p = small(600, 0.631, 4, SizeDistribution::lognormal);
  expect_meets_targets(p, generate_packing(p));
}

TEST(Packing, ContactStatisticsEqualBruteForce) {
  const auto p = small(700, 0.565, 5, SizeDistribution::lognormal);
  Configuration c = generate_packing(p);
  // At the packing itself and at affine scalings that move pairs across the contact band.
  for (double scale : {1.0, 0.996, 1.004, 1.01}) {
    Configuration s = c;
    s.box_m *= scale;
    for (auto& x : s.position_m) x *= scale;
    const CoordinationStats st = coordination_stats(s, p.contact_eta);
    const Brute b = brute_force(s, p.contact_eta);
    EXPECT_EQ(st.histogram, b.histogram) << "scale " << scale;  // exact integer counts
    EXPECT_DOUBLE_EQ(st.mean_z, b.mean_z) << "scale " << scale;
    EXPECT_DOUBLE_EQ(st.max_overlap_fraction, b.max_overlap_fraction) << "scale " << scale;
  }
  // The histogram stored in the metadata is the same count.
  const Brute b = brute_force(c, p.contact_eta);
  std::string h;
  for (std::size_t k = 0; k < b.histogram.size(); ++k) h += (k ? "," : "") + std::to_string(b.histogram[k]);
  EXPECT_EQ(c.meta.at("z_histogram"), h);
}

TEST(Packing, SameSeedGivesIdenticalBytesForAnyThreadCount) {
  auto p = small(500, 0.556, 5);
  const std::string a = without_timings_bytes(generate_packing(p), "det_a");
  const std::string b = without_timings_bytes(generate_packing(p), "det_b");
  EXPECT_EQ(a, b);
  // Forces are summed per particle in a fixed order and global sums over fixed blocks, so the
  // thread count does not change a bit (only the recorded "threads" key differs).
  p.threads = 2;
  Configuration c2 = generate_packing(p);
  c2.meta["threads"] = "1";
  EXPECT_EQ(without_timings_bytes(c2, "det_c"), a);
  p.threads = 1;
  p.seed = 8;
  EXPECT_NE(without_timings_bytes(generate_packing(p), "det_d"), a);
}

TEST(Packing, LognormalRadiiHaveRequestedStatistics) {
  PackingParams p;
  p.distribution = SizeDistribution::lognormal;
  p.n_particles = 40000;
  p.median_radius_m = 75e-9;
  p.sigma_ln = 0.30;
  p.truncation_sigma = 3;
  const auto r = draw_radii_m(p);
  double s = 0, s2 = 0, lo = 1, hi = 0;
  for (double x : r) {
    const double l = std::log(x);
    s += l;
    s2 += l * l;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  const double n = static_cast<double>(r.size());
  const double mean = s / n, sd = std::sqrt(s2 / n - mean * mean);
  // Truncation at +-3 sigma narrows the SD: sigma sqrt(1 - 2 a phi(a) / (2 Phi(a) - 1)), a = 3.
  const double a = 3, phi = std::exp(-a * a / 2) / std::sqrt(2 * kPi), mass = std::erf(a / std::sqrt(2.0));
  const double sd_expected = 0.30 * std::sqrt(1 - 2 * a * phi / mass);
  EXPECT_NEAR(mean, std::log(75e-9), 0.01);  // brief: within 0.01 (standard error here 0.0015)
  EXPECT_NEAR(sd, sd_expected, 0.01);        // brief: within 0.01
  EXPECT_NEAR(sd, 0.30, 0.01);               // and of the parameter itself (truncation: -0.004)
  EXPECT_GE(lo, 75e-9 * std::exp(-0.9) * (1 - 1e-12));
  EXPECT_LE(hi, 75e-9 * std::exp(0.9) * (1 + 1e-12));
  // Another seed draws other radii.
  p.seed = 2;
  EXPECT_NE(draw_radii_m(p), r);
}

TEST(Packing, UnreachableHighZIsRefusedWithClosestZ) {
  // Z0 = 9 at 0.556: the attraction packs frictionless spheres into amorphous clusters whose
  // mean Z saturates near 6.5 by the 1.008 criterion; 9 would need crystalline order.
  auto p = small(400, 0.556, 9);
  p.max_iterations = 20000;  // enough to see the saturation, keeps the test short
  try {
    generate_packing(p);
    FAIL() << "expected UnreachablePacking";
  } catch (const UnreachablePacking& e) {
    EXPECT_LT(e.closest_z, 8.5);
    EXPECT_GT(e.closest_z, 3.0);  // a Z the attraction did reach, not the Z of the growth (0)
    EXPECT_NE(std::string(e.what()).find("closest Z reached"), std::string::npos) << e.what();
  }
}

TEST(Packing, UnreachableLowZAtHighMonoDensityIsRefused) {
  // At 0.630 mono the hard growth leaves Z ~ 6.5; the soft inflation (step 2b) opens gaps but
  // still leaves Z ~ 2 (the inflated spheres press the true ones into some contacts), and step 3
  // only adds contacts: Z0 = 0.5 cannot be met.
  const auto p = small(400, 0.630, 0.5);
  try {
    generate_packing(p);
    FAIL() << "expected UnreachablePacking";
  } catch (const UnreachablePacking& e) {
    EXPECT_GT(e.closest_z, 0.55);  // outside the +-0.05 acceptance of Z0
    EXPECT_NE(std::string(e.what()).find("closest Z reached"), std::string::npos) << e.what();
  }
}

TEST(Packing, WithoutSoftInflationDenseMonoLowZIsRefused) {
  // The protocol before step 2b: the hard growth alone leaves Z above 6 at 0.630.
  // (Or, in small boxes, the hard growth jams short of the full radii.)
  auto p = small(600, 0.630, 4);
  p.gap_envelope = 0;
  EXPECT_THROW(generate_packing(p), UnreachablePacking);
}

// The dense setups of the paper scaled down: setup 3 (mono at 0.630), where the soft inflation
// (step 2b) opens the gaps that step 3 closes to Z0, and setup 4 (log-normal at 0.631) at Z0 = 6,
// which needs the extended attraction of step 3.
struct DenseCase {
  const char* name;
  long n;
  double density;
  double z0;
  SizeDistribution distribution;
  std::uint64_t seed;
  bool inflated;  // step 2b must have run (setup 4 may use it or not)
};
class DensePacking : public ::testing::TestWithParam<DenseCase> {};

TEST_P(DensePacking, MeetsTargets) {
  const DenseCase& k = GetParam();
  auto p = small(k.n, k.density, k.z0, k.distribution);
  p.seed = k.seed;
  const Configuration c = generate_packing(p);
  expect_meets_targets(p, c);  // density +- 0.002, Z +- 0.05, overlap < 0.5 %
  if (k.inflated) {
    EXPECT_GT(std::stod(c.meta.at("growth.inflated_to")), 1.0);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Packing, DensePacking,
    ::testing::Values(DenseCase{"Setup3Z4", 600, 0.630, 4, SizeDistribution::mono, 7, true},
                      DenseCase{"Setup3Z5", 600, 0.630, 5, SizeDistribution::mono, 7, true},
                      DenseCase{"Setup3Z6", 600, 0.630, 6, SizeDistribution::mono, 7, true},
                      DenseCase{"Setup4Z6", 600, 0.631, 6, SizeDistribution::lognormal, 7, false},
                      DenseCase{"Setup4Z6At2000", 2000, 0.631, 6, SizeDistribution::lognormal, 3, false}),
    [](const ::testing::TestParamInfo<DenseCase>& i) { return std::string(i.param.name); });

TEST(Packing, DenseSamplesAreDeterministic) {
  // Soft inflation (step 2b) and a long step 3 from the gaps it leaves: same seed, same bytes.
  // (Thread-count independence: SameSeedGivesIdenticalBytesForAnyThreadCount; the new kernels
  // sum in the same fixed order.)
  const auto p = small(300, 0.630, 6);
  const Configuration c = generate_packing(p);
  EXPECT_GT(std::stod(c.meta.at("growth.inflated_to")), 1.0);
  EXPECT_EQ(without_timings_bytes(generate_packing(p), "det_dense_b"), without_timings_bytes(c, "det_dense_a"));
}

TEST(Packing, BadParametersAreRefused) {
  EXPECT_THROW(generate_packing(small(1, 0.556, 4)), InputError);
  EXPECT_THROW(generate_packing(small(500, 0.9, 4)), InputError);
  EXPECT_THROW(generate_packing(small(500, 0.556, -1)), InputError);
  auto p = small(500, 0.556, 4, SizeDistribution::lognormal);
  p.sigma_ln = 0;
  EXPECT_THROW(generate_packing(p), InputError);
  // Too few particles for the interaction range in the box.
  EXPECT_THROW(generate_packing(small(20, 0.556, 4)), InputError);
}

TEST(PackCli, WritesAReadablePackingAndRefusesBadInput) {
  const sinter::test::TempDir tmp("pack_cli");
  const fs::path dir = tmp.path;
  const fs::path out = dir / "p.sinp";
  const std::string base = std::string(SINTER_BINARY) + " pack --quiet --n 300 --density 0.556 --z0 4 --seed 3";
  ASSERT_EQ(std::system((base + " --out " + out.string() + " 2>/dev/null").c_str()), 0);
  const Configuration c = read_configuration(out.string());
  EXPECT_EQ(c.size(), 300u);
  EXPECT_NEAR(std::stod(c.meta.at("mean_z")), 4, 0.05);  // acceptance: mean Z +- 0.05
  EXPECT_EQ(c.meta.at("seed"), "3");
  // XYZ output of the same packing has the same positions.
  const fs::path xyz = dir / "p.xyz";
  ASSERT_EQ(std::system((base + " --out " + xyz.string() + " 2>/dev/null").c_str()), 0);
  const Configuration cx = read_configuration(xyz.string());
  ASSERT_EQ(cx.size(), c.size());
  EXPECT_EQ(cx.position_m[17], c.position_m[17]);
  // Errors: non-zero exit, nothing written.
  const fs::path bad = dir / "bad.sinp";
  EXPECT_NE(std::system((base + " --out " + (dir / "bad.pdb").string() + " 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((std::string(SINTER_BINARY) + " pack --quiet --n 300 --density 0.556 --z0 9 --out " +
                         bad.string() + " 2>/dev/null").c_str()), 0);
  EXPECT_NE(std::system((std::string(SINTER_BINARY) + " pack --quiet --n 300 --density 1.5 --z0 4 --out " +
                         bad.string() + " 2>/dev/null").c_str()), 0);
  EXPECT_FALSE(fs::exists(bad));
  EXPECT_FALSE(fs::exists(dir / "bad.pdb"));
}
