#pragma once
// Periodic cell grid (binning) for spheres of any size mix: the one binning and the one walk over
// the cells around a cell that every neighbour search uses (neighbor_search.hpp builds the Verlet
// lists of the solver and the packing generator on it; the generator's placement queries it;
// spatial sorts and contact statistics visit its pairs).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "sinter/types.hpp"

namespace sinter {

class CellList {
 public:
  // How a coordinate maps to its cell. Each fixes the particle order of existing outputs, so
  // both stay: `fraction` takes positions anywhere (floor of the wrapped fraction x / box times
  // the cells a side; the solver's sort and half lists), `width` positions in [0, box) (x over
  // the cell width; the packing generator's full lists and placement).
  enum class Binning { fraction, width };

  // Bins `position_m` (wrapped into [0, box)) into cubic cells of edge >= cutoff_m.
  void build(const std::vector<Vec3>& position_m, double box_m, double cutoff_m) {
    build(position_m.empty() ? nullptr : position_m[0].data(), static_cast<int>(position_m.size()), box_m,
          cutoff_m, 1, Binning::fraction);
  }
  // Bins n positions (x, y, z interleaved) into cells of edge >= cutoff_m / subdivisions;
  // n = 0 gives the geometry only (cell_of, for_each_cell_near).
  void build(const double* xyz, int n, double box_m, double cutoff_m, int subdivisions, Binning binning);

  // Calls f(i, j, d) with i < j for each pair whose minimum-image separation d = x_j - x_i has
  // |d| < cutoff_m. Order is deterministic (by cell, then by particle index).
  template <class F>
  void for_each_pair(const std::vector<Vec3>& position_m, F&& f) const;

  // Cells of particle-index ranges, for callers that parallelise over cells.
  int cells_per_side() const { return n_; }
  const std::vector<int>& cell_start() const { return cell_start_; }  // size n^3 + 1
  const std::vector<int>& cell_particles() const { return cell_particles_; }
  int cell_coord(double x) const {
    if (binning_ == Binning::width) return std::min(n_ - 1, static_cast<int>(x / width_));
    double f = x / box_;
    f -= std::floor(f);
    return std::min(n_ - 1, static_cast<int>(f * n_));
  }
  int cell_of(const double* p) const { return (cell_coord(p[0]) * n_ + cell_coord(p[1])) * n_ + cell_coord(p[2]); }
  int cell_of(const Vec3& x) const { return cell_of(x.data()); }
  // The cell of p and p's position inside it (offset[k] in [0, cell width]: what
  // for_each_cell_near culls by).
  int cell_of(const double* p, double* offset) const {
    int a[3];
    for (int k = 0; k < 3; ++k) {
      a[k] = cell_coord(p[k]);
      if (binning_ == Binning::width) {
        offset[k] = p[k] - a[k] * width_;
      } else {
        double f = p[k] / box_;
        f -= std::floor(f);
        offset[k] = std::clamp(f * box_ - a[k] * width_, 0.0, width_);
      }
    }
    return (a[0] * n_ + a[1]) * n_ + a[2];
  }
  double box_m() const { return box_; }
  double cutoff_m() const { return cutoff_; }
  double cell_width() const { return width_; }  // box / cells a side
  // With at least 2 subdivisions + 1 cells a side the cells around a cell are distinct and the
  // periodic image of a neighbour follows from the wrap of its cell index.
  bool images_by_cell() const { return n_ >= 2 * sub_ + 1; }

  // Visits the distinct cells within `subdivisions` cells of cell c along each axis (periodic),
  // in a fixed order (dx, then dy, then dz, each from -subdivisions up): f(cc, wx, wy, wz), with
  // w = +1 (-1) where the cell index wrapped up (down) past the box face (meaningful when
  // images_by_cell()). With `range` finite (and offset[3] the point's position inside cell c)
  // the cells whose nearest face is at least `range` from the point are skipped.
  template <class F>
  void for_each_cell_near(int c, const double* offset, double range, F&& f) const;
  static constexpr double kAllCells = std::numeric_limits<double>::infinity();

  // Visits pairs (i, j), i < j, with i in cell `c`: the per-cell work unit of for_each_pair.
  template <class F>
  void for_each_pair_in_cell(int c, const std::vector<Vec3>& position_m, F&& f) const;

 private:
  double box_ = 0, cutoff_ = 0, width_ = 0;
  int n_ = 0, sub_ = 1;
  Binning binning_ = Binning::fraction;
  std::vector<int> cell_start_, cell_particles_;
};

template <class F>
void CellList::for_each_cell_near(int c, const double* offset, double range, F&& f) const {
  const int s = sub_, n = n_;
  const int cz = c % n, cy = (c / n) % n, cx = c / (n * n);
  const double h = width_, r2 = range * range;
  // distance from the point to the cells k to the side along an axis (0 for its own)
  auto gap = [&](int k, double xloc) {
    return k > 0 ? (k - 1) * h + (h - xloc) : (k < 0 ? (-k - 1) * h + xloc : 0.0);
  };
  const bool cull = range < kAllCells;
  const bool distinct = images_by_cell();
  int seen[343];  // (2 * 3 subdivisions + 1)^3 at most; only filled when cells repeat
  int nseen = 0;
  auto wrap = [n](int a) { return a < 0 ? 1 : (a >= n ? -1 : 0); };
  auto index = [n](int a, int w) {
    const int b = a + w * n;
    return b >= 0 && b < n ? b : ((a % n) + n) % n;  // the modulo only for fewer cells than subdivisions
  };
  for (int dx = -s; dx <= s; ++dx) {
    const double gx = cull ? gap(dx, offset[0]) : 0.0;
    if (cull && gx * gx >= r2) continue;
    for (int dy = -s; dy <= s; ++dy) {
      const double gy = cull ? gap(dy, offset[1]) : 0.0;
      if (cull && gx * gx + gy * gy >= r2) continue;
      for (int dz = -s; dz <= s; ++dz) {
        if (cull) {
          const double gz = gap(dz, offset[2]);
          if (gx * gx + gy * gy + gz * gz >= r2) continue;
        }
        const int ax = cx + dx, ay = cy + dy, az = cz + dz;
        const int wx = wrap(ax), wy = wrap(ay), wz = wrap(az);
        const int cc = (index(ax, wx) * n + index(ay, wy)) * n + index(az, wz);
        if (!distinct) {
          if (std::find(seen, seen + nseen, cc) != seen + nseen) continue;
          seen[nseen++] = cc;
        }
        f(cc, wx, wy, wz);
      }
    }
  }
}

template <class F>
void CellList::for_each_pair_in_cell(int c, const std::vector<Vec3>& x, F&& f) const {
  const double rc2 = cutoff_ * cutoff_;
  for_each_cell_near(c, nullptr, kAllCells, [&](int nc, int, int, int) {
    for (int a = cell_start_[c]; a < cell_start_[c + 1]; ++a) {
      const int i = cell_particles_[a];
      for (int b = cell_start_[nc]; b < cell_start_[nc + 1]; ++b) {
        const int j = cell_particles_[b];
        if (j <= i) continue;
        const Vec3 d = minimum_image(x[j] - x[i], box_);
        if (d.squaredNorm() < rc2) f(i, j, d);
      }
    }
  });
}

template <class F>
void CellList::for_each_pair(const std::vector<Vec3>& x, F&& f) const {
  const int ncell = n_ * n_ * n_;
  for (int c = 0; c < ncell; ++c) for_each_pair_in_cell(c, x, f);
}

}  // namespace sinter
