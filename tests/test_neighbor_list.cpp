// Contact counting: the cell-list/Verlet contacts equal a brute-force O(N^2) count exactly, at
// several affine scalings (the shrinking box) of a random log-normal packing (radius ratio ~6).
#include <gtest/gtest.h>

#include <random>

#include "sinter/neighbor_list.hpp"
#include "support/lattices.hpp"

using namespace sinter;

namespace {
std::vector<std::pair<int, int>> ids(const std::vector<ContactGeometry>& c) {
  std::vector<std::pair<int, int>> v;
  for (const auto& g : c) v.emplace_back(g.i, g.j);
  return v;
}
}  // namespace

TEST(NeighborList, EqualsBruteForceUnderAffineShrinkAndJitter) {
  Configuration c = test::random_packing(2000, 75e-9, 0.3, 0.5, 11);
  const double rmin = *std::min_element(c.radius_m.begin(), c.radius_m.end());
  const double rmax = *std::max_element(c.radius_m.begin(), c.radius_m.end());
  ASSERT_GT(rmax / rmin, 4.0);  // a real size mix
  NeighborList list;
  const double skin = 0.05 * rmax;
  list.build(c.position_m, c.radius_m, c.box_m, 1.008, skin, 2);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0, 1);
  int reused = 0, rebuilt = 0;
  for (double lambda : {1.0, 0.9995, 0.999, 0.998, 0.995, 0.99, 0.98, 0.95}) {
    Configuration s = c;
    s.box_m *= lambda;
    for (auto& x : s.position_m) {
      x = x * lambda + Vec3(g(rng), g(rng), g(rng)) * 1e-3 * rmin;
      for (int k = 0; k < 3; ++k) x[k] -= s.box_m * std::floor(x[k] / s.box_m);
    }
    if (list.needs_rebuild(s.position_m, s.box_m)) {
      list.build(s.position_m, s.radius_m, s.box_m, 1.008, skin, 2);
      ++rebuilt;
    } else {
      ++reused;
    }
    std::vector<ContactGeometry> fast;
    list.find_contacts(s.position_m, s.radius_m, s.box_m, fast, 2);
    const auto slow = brute_force_contacts(s.position_m, s.radius_m, s.box_m, 1.008);
    ASSERT_GT(slow.size(), 1000u);
    EXPECT_EQ(ids(fast), ids(slow)) << "lambda = " << lambda;  // exact equality of the sets
  }
  EXPECT_GE(reused, 2);   // the skin logic is exercised without a rebuild ...
  EXPECT_GE(rebuilt, 1);  // ... and the rebuild criterion fires
}

TEST(NeighborList, SmallBoxFewCells) {
  // Fewer than three cells per side: neighbouring cells repeat and must be visited once.
  const Configuration c = test::sc_lattice(3, 75e-9, 1.99);
  NeighborList list;
  list.build(c.position_m, c.radius_m, c.box_m, 1.008, 5e-9, 1);
  std::vector<ContactGeometry> fast;
  list.find_contacts(c.position_m, c.radius_m, c.box_m, fast, 1);
  EXPECT_EQ(ids(fast), ids(brute_force_contacts(c.position_m, c.radius_m, c.box_m, 1.008)));
  EXPECT_EQ(fast.size(), 81u);  // 27 particles x 6 / 2
}
