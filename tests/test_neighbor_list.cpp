// Contact counting: the cell-list/Verlet contacts equal a brute-force O(N^2) count exactly, at
// several affine scalings (the shrinking box) of a random log-normal packing (radius ratio ~6).
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "sinter/neighbor_list.hpp"
#include "sinter/neighbor_search.hpp"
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

// The one builder (neighbor_search.hpp): its full list (the packing generator's) and half list
// (the solver's) each hold exactly the pairs a brute-force search finds, the full list's image
// shifts give the minimum-image separation, and neither depends on the thread count.
namespace {
struct Flat {
  std::vector<double> x, r;
  double box = 0;
  int n = 0;
};
Flat flat(const Configuration& c) {
  Flat f;
  f.box = c.box_m;
  f.n = static_cast<int>(c.size());
  for (const auto& p : c.position_m)
    for (int k = 0; k < 3; ++k) f.x.push_back(p[k]);
  f.r = c.radius_m;
  return f;
}
// Every (i, j), j != i, with |minimum image (x_j - x_i)| < factor (r_i + r_j) + reach + skin.
std::vector<std::vector<int>> brute_rows(const Flat& f, const NeighborRequest& q) {
  std::vector<std::vector<int>> rows(f.n);
  for (int i = 0; i < f.n; ++i)
    for (int j = 0; j < f.n; ++j) {
      if (j == i) continue;
      const Vec3 d = minimum_image(Vec3(f.x[3 * j] - f.x[3 * i], f.x[3 * j + 1] - f.x[3 * i + 1],
                                        f.x[3 * j + 2] - f.x[3 * i + 2]),
                                   f.box);
      const double cut = q.factor * (f.r[i] + f.r[j]) + q.reach + q.skin;
      if (d.squaredNorm() < cut * cut) rows[i].push_back(j);
    }
  return rows;
}
void expect_full_list_exact(const Flat& f, NeighborRequest q) {
  q.list = NeighborRequest::List::full;
  q.threads = 1;
  NeighborPairs one, two;
  build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, one);
  q.threads = 2;
  build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, two);
  EXPECT_EQ(one.start, two.start);  // the same rows, in the same order, for any thread count
  EXPECT_EQ(one.nbr, two.nbr);
  EXPECT_EQ(one.shift, two.shift);
  const auto want = brute_rows(f, q);
  long entries = 0;
  for (int i = 0; i < f.n; ++i) {
    std::vector<int> row(one.nbr.begin() + one.start[i], one.nbr.begin() + one.start[i + 1]);
    for (int e = one.start[i]; e < one.start[i + 1]; ++e) {
      const int j = one.nbr[e];
      for (int k = 0; k < 3; ++k) {  // the stored image is the nearest one (exactly: +-L or 0 added)
        const double d = f.x[3 * j + k] - f.x[3 * i + k] + f.box * one.shift[3 * e + k];
        EXPECT_LE(std::abs(d), 0.5 * f.box) << "pair " << i << ", " << j;
      }
    }
    std::sort(row.begin(), row.end());
    EXPECT_EQ(row, want[i]) << "row " << i;
    entries += static_cast<long>(row.size());
  }
  EXPECT_GT(entries, 4L * f.n);  // a real list, not a trivially empty one
}
}  // namespace

TEST(NeighborSearch, FullListEqualsBruteForceWithImages) {
  // Log-normal radii (ratio > 4), positions in [0, box): the generator's request (2 cells per
  // cutoff, cells out of a particle's range skipped) with and without an absolute reach.
  const Flat f = flat(test::random_packing(1500, 1.0, 0.3, 0.5, 3));
  NeighborRequest q = {.list = NeighborRequest::List::full, .factor = 1.02, .skin = 0.3, .subdivisions = 2};
  expect_full_list_exact(f, q);
  q.factor = 1.25;
  q.reach = 1.5;
  expect_full_list_exact(f, q);
}

TEST(NeighborSearch, FullListInSmallBoxTakesNearestImage) {
  // Fewer than 2 x 2 + 1 cells a side: cells repeat around a particle, each is searched once and
  // the image is the nearest one.
  const Flat f = flat(test::random_packing(120, 1.0, 0.1, 0.5, 4));
  const double rmax = *std::max_element(f.r.begin(), f.r.end());
  // the cutoff 0.42 box: 4 cells a side
  const NeighborRequest q{
      .list = NeighborRequest::List::full, .factor = 1.1, .skin = 0.42 * f.box - 1.1 * 2 * rmax, .subdivisions = 2};
  CellList grid;
  grid.build(f.x.data(), f.n, f.box, q.factor * 2 * rmax + q.skin, 2, CellList::Binning::width);
  ASSERT_FALSE(grid.images_by_cell());
  expect_full_list_exact(f, q);
}

TEST(NeighborSearch, HalfListIsTheUpperHalfOfTheFullList) {
  // The solver's request: each pair once, i < j, sorted; the same pairs as the full list.
  const Flat f = flat(test::random_packing(1500, 1.0, 0.3, 0.5, 5));
  NeighborRequest q{.list = NeighborRequest::List::half, .factor = 1.008, .skin = 0.1, .threads = 2};
  NeighborPairs half, full;
  build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, half);
  q.list = NeighborRequest::List::full;
  q.subdivisions = 2;
  build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, full);
  std::vector<std::pair<int, int>> upper;
  for (int i = 0; i < f.n; ++i)
    for (int e = full.start[i]; e < full.start[i + 1]; ++e)
      if (full.nbr[e] > i) upper.emplace_back(i, full.nbr[e]);
  std::sort(upper.begin(), upper.end());
  ASSERT_GT(half.pairs.size(), 1000u);
  EXPECT_EQ(half.pairs, upper);
}

TEST(NeighborSearch, RefreshedRowsEqualBruteForceAtTheNewReferencePositions) {
  // The generator's list after some particles moved: their rows searched anew, their old
  // entries elsewhere replaced. The result must be the full list of the new positions (rows as
  // sets, images nearest), with symmetric entries, as if built from scratch.
  Flat f = flat(test::random_packing(1500, 1.0, 0.3, 0.5, 6));
  const NeighborRequest q = {.list = NeighborRequest::List::full, .factor = 1.02, .skin = 0.3, .subdivisions = 2};
  NeighborPairs list;
  build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, list);
  const double rmax = *std::max_element(f.r.begin(), f.r.end());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int round = 0; round < 3; ++round) {  // refreshes on refreshes
    std::vector<int> movers;
    for (int i = round; i < f.n; i += 37) movers.push_back(i);
    for (int m : movers)
      for (int k = 0; k < 3; ++k) {  // a jump of up to 3 r_max, wrapped into the box
        double& xk = f.x[3 * m + k];
        xk += 3 * rmax * u(rng);
        xk -= f.box * std::floor(xk / f.box);
        if (!(xk < f.box)) xk = 0;
      }
    refresh_full_rows(q, f.x.data(), f.r.data(), f.n, f.box, movers, list);
    const auto want = brute_rows(f, q);
    long entries = 0;
    for (int i = 0; i < f.n; ++i) {
      std::vector<int> row(list.nbr.begin() + list.start[i], list.nbr.begin() + list.start[i + 1]);
      for (int e = list.start[i]; e < list.start[i + 1]; ++e)
        for (int k = 0; k < 3; ++k) {
          const double d = f.x[3 * list.nbr[e] + k] - f.x[3 * i + k] + f.box * list.shift[3 * e + k];
          EXPECT_LE(std::abs(d), 0.5 * f.box) << "round " << round << " pair " << i << ", " << list.nbr[e];
        }
      std::sort(row.begin(), row.end());
      EXPECT_EQ(row, want[i]) << "round " << round << " row " << i;
      entries += static_cast<long>(row.size());
    }
    EXPECT_GT(entries, 4L * f.n);
  }
}

// The half list searches each pair from its larger member (radius, then index) within that
// member's own range: exactly the brute-force pairs for a size mix, for equal radii (every pair a
// tie, broken by index) and for positions outside [0, box) (binned by their wrapped fraction),
// with one and two threads.
TEST(NeighborSearch, HalfListEqualsBruteForceForSizeMixTiesAndUnwrappedPositions) {
  for (const double sigma : {0.3, 0.0}) {
    Flat f = flat(test::random_packing(1200, 1.0, sigma, 0.5, 7));
    for (int i = 0; i < f.n; i += 3) f.x[3 * i + (i % 3)] += (i % 2 ? 1 : -2) * f.box;  // images
    const NeighborRequest base{.list = NeighborRequest::List::half, .factor = 1.008, .skin = 0.1};
    const auto rows = brute_rows(f, base);
    std::vector<std::pair<int, int>> want;
    for (int i = 0; i < f.n; ++i)
      for (int j : rows[i])
        if (j > i) want.emplace_back(i, j);
    std::sort(want.begin(), want.end());
    ASSERT_GT(want.size(), 1000u) << "sigma " << sigma;
    for (const int threads : {1, 2}) {
      NeighborRequest q = base;
      q.threads = threads;
      NeighborPairs half;
      build_neighbor_list(q, f.x.data(), f.r.data(), f.n, f.box, half);
      EXPECT_EQ(half.pairs, want) << "sigma " << sigma << ", threads " << threads;
    }
  }
}
