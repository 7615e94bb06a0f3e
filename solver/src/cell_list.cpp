#include "sinter/cell_list.hpp"

#include <algorithm>
#include <cmath>

namespace sinter {

int CellList::cell_of(const Vec3& x) const {
  int idx[3];
  for (int k = 0; k < 3; ++k) {
    double f = x[k] / box_;
    f -= std::floor(f);
    idx[k] = std::min(n_ - 1, static_cast<int>(f * n_));
  }
  return (idx[0] * n_ + idx[1]) * n_ + idx[2];
}

void CellList::build(const std::vector<Vec3>& x, double box_m, double cutoff_m) {
  if (!(box_m > 0) || !(cutoff_m > 0)) throw std::invalid_argument("CellList: box and cutoff must be positive");
  if (cutoff_m > 0.5 * box_m) throw std::invalid_argument("CellList: cutoff exceeds half the box");
  box_ = box_m;
  cutoff_ = cutoff_m;
  n_ = std::max(1, static_cast<int>(std::floor(box_m / cutoff_m)));
  n_ = std::min(n_, 1024);
  const int ncell = n_ * n_ * n_;
  std::vector<int> cell(x.size());
  cell_start_.assign(ncell + 1, 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    cell[i] = cell_of(x[i]);
    ++cell_start_[cell[i] + 1];
  }
  for (int c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(x.size());
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < x.size(); ++i) cell_particles_[fill[cell[i]]++] = static_cast<int>(i);
}

}  // namespace sinter
