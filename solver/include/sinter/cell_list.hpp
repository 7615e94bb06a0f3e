#pragma once
// Periodic cell list (binning) for spheres of any size mix: every pair closer than `cutoff_m`
// is visited exactly once. Used by the Verlet neighbour list and the packing generator.
#include <vector>

#include "sinter/types.hpp"

namespace sinter {

class CellList {
 public:
  // Bins `position_m` (wrapped into [0, box)) into cubic cells of edge >= cutoff_m.
  void build(const std::vector<Vec3>& position_m, double box_m, double cutoff_m);

  // Calls f(i, j, d) with i < j for each pair whose minimum-image separation d = x_j - x_i has
  // |d| < cutoff_m. Order is deterministic (by cell, then by particle index).
  template <class F>
  void for_each_pair(const std::vector<Vec3>& position_m, F&& f) const;

  // Cells of particle-index ranges, for callers that parallelise over cells.
  int cells_per_side() const { return n_; }
  const std::vector<int>& cell_start() const { return cell_start_; }  // size n^3 + 1
  const std::vector<int>& cell_particles() const { return cell_particles_; }
  int cell_of(const Vec3& x) const;
  double box_m() const { return box_; }
  double cutoff_m() const { return cutoff_; }

  // Visits pairs (i, j), i < j, with i in cell `c`: the per-cell work unit of for_each_pair.
  template <class F>
  void for_each_pair_in_cell(int c, const std::vector<Vec3>& position_m, F&& f) const;

 private:
  double box_ = 0, cutoff_ = 0;
  int n_ = 0;
  std::vector<int> cell_start_, cell_particles_;
};

template <class F>
void CellList::for_each_pair_in_cell(int c, const std::vector<Vec3>& x, F&& f) const {
  const double rc2 = cutoff_ * cutoff_;
  const int cz = c % n_, cy = (c / n_) % n_, cx = c / (n_ * n_);
  // With fewer than 3 cells per side the 27 neighbours repeat: visit each distinct cell once.
  int seen[27];
  int nseen = 0;
  for (int dx = -1; dx <= 1; ++dx)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dz = -1; dz <= 1; ++dz) {
        const int nx = (cx + dx + n_) % n_, ny = (cy + dy + n_) % n_, nz = (cz + dz + n_) % n_;
        const int nc = (nx * n_ + ny) * n_ + nz;
        bool dup = false;
        for (int k = 0; k < nseen; ++k) dup |= (seen[k] == nc);
        if (dup) continue;
        seen[nseen++] = nc;
        for (int a = cell_start_[c]; a < cell_start_[c + 1]; ++a) {
          const int i = cell_particles_[a];
          for (int b = cell_start_[nc]; b < cell_start_[nc + 1]; ++b) {
            const int j = cell_particles_[b];
            if (j <= i) continue;
            const Vec3 d = minimum_image(x[j] - x[i], box_);
            if (d.squaredNorm() < rc2) f(i, j, d);
          }
        }
      }
}

template <class F>
void CellList::for_each_pair(const std::vector<Vec3>& x, F&& f) const {
  const int ncell = n_ * n_ * n_;
  for (int c = 0; c < ncell; ++c) for_each_pair_in_cell(c, x, f);
}

}  // namespace sinter
