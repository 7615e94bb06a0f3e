#include "sinter/cell_list.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sinter {

void CellList::build(const double* x, int np, double box_m, double cutoff_m, int subdivisions, Binning binning) {
  if (!(box_m > 0) || !(cutoff_m > 0)) throw std::invalid_argument("CellList: box and cutoff must be positive");
  if (subdivisions < 1 || subdivisions > 3) throw std::invalid_argument("CellList: subdivisions must be 1, 2 or 3");
  // Each pair is visited once only while the cutoff is within half the box (minimum image); the
  // generator's lists check their range themselves (a wider list there takes the nearest image).
  if (binning == Binning::fraction && cutoff_m > 0.5 * box_m)
    throw std::invalid_argument("CellList: cutoff exceeds half the box");
  box_ = box_m;
  cutoff_ = cutoff_m;
  sub_ = subdivisions;
  binning_ = binning;
  n_ = std::max(1, static_cast<int>(std::floor(subdivisions * box_m / cutoff_m)));
  // Bounded memory for the solver's grids; the generator's have no bound (their cell count fixes
  // the order of a packing's list, hence its bytes).
  if (binning == Binning::fraction) n_ = std::min(n_, 1024);
  width_ = box_m / n_;
  const int ncell = n_ * n_ * n_;
  std::vector<int> cell(np);
  cell_start_.assign(ncell + 1, 0);
  for (int i = 0; i < np; ++i) {
    cell[i] = cell_of(x + 3 * static_cast<long>(i));
    ++cell_start_[cell[i] + 1];
  }
  for (int c = 0; c < ncell; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(np);
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (int i = 0; i < np; ++i) cell_particles_[fill[cell[i]]++] = i;
}

}  // namespace sinter
