#include "sinter/neighbor_search.hpp"

#include <algorithm>
#include <cmath>

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sinter {
namespace {

int thread_id() {
#ifdef _OPENMP
  return omp_get_thread_num();
#else
  return 0;
#endif
}

// Each pair from its larger member (by radius, then index) within that member's own range
// factor 2 r_i + reach + skin, which covers every partner no larger than it, on cells of up to a
// third of the largest pair's range: a small sphere scans the few cells near it instead of the
// largest pair's stencil (with log-normal radii most of those tests met pairs that no contact
// could join; benchmarks 28). Per-thread lists over static particle ranges, concatenated, sorted:
// the list does not depend on the thread count or the search.
void build_half(const NeighborRequest& q, const double* xyz, const double* r, int n, double box, double rmax,
                std::vector<std::pair<int, int>>& pairs) {
  std::vector<Vec3> x(n);
  for (int i = 0; i < n; ++i) x[i] = Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  const double cutoff = q.factor * 2 * rmax + q.reach + q.skin;
  // Cells about a median sphere's range (at most 3 per largest range): equal spheres keep one
  // cell per range, where finer cells would only add empty ones to each scan.
  std::vector<double> sorted_r(r, r + n);
  std::nth_element(sorted_r.begin(), sorted_r.begin() + n / 2, sorted_r.end());
  const double median_range = n ? q.factor * 2 * sorted_r[n / 2] + q.reach + q.skin : cutoff;
  const int sub = std::clamp(static_cast<int>(cutoff / median_range), 1, 3);
  CellList cells;
  cells.build(xyz, n, box, cutoff, sub, CellList::Binning::fraction);
  if (sub > 1 && !cells.images_by_cell()) cells.build(xyz, n, box, cutoff, 1, CellList::Binning::fraction);
  const double width = cells.cell_width();
  const std::vector<int>& start = cells.cell_start();
  const std::vector<int>& members = cells.cell_particles();
  const int threads = std::max(1, q.threads);
  std::vector<std::vector<std::pair<int, int>>> part(threads);
#pragma omp parallel num_threads(threads)
  {
    int tid = thread_id(), nt = 1;
#ifdef _OPENMP
    nt = omp_get_num_threads();
#endif
    auto& mine = part[tid];
    const int i0 = static_cast<int>(static_cast<long>(n) * tid / nt);
    const int i1 = static_cast<int>(static_cast<long>(n) * (tid + 1) / nt);
    for (int i = i0; i < i1; ++i) {
      double offset[3];
      const int c = cells.cell_of(x[i].data(), offset);
      // The cells' culling is by face distance; the margin keeps round-off from dropping one.
      const double range = q.factor * 2 * r[i] + q.reach + q.skin;
      cells.for_each_cell_near(c, offset, range * (1 + 1e-9) + 1e-9 * width, [&](int nc, int, int, int) {
        for (int b = start[nc]; b < start[nc + 1]; ++b) {
          const int j = members[b];
          if (!(r[j] < r[i] || (r[j] == r[i] && j < i))) continue;
          const int lo = std::min(i, j), hi = std::max(i, j);
          const Vec3 d = minimum_image(x[hi] - x[lo], box);
          const double cut = q.factor * (r[lo] + r[hi]) + q.reach + q.skin;
          if (d.squaredNorm() < cut * cut) mine.emplace_back(lo, hi);
        }
      });
    }
  }
  pairs.clear();
  for (auto& p : part) pairs.insert(pairs.end(), p.begin(), p.end());
  std::sort(pairs.begin(), pairs.end());
}

// The grid a full list is searched on: cells of edge cutoff / subdivisions, where the cutoff is
// the largest pair's factor * 2 r_max + reach + skin.
CellList full_list_grid(const NeighborRequest& q, const double* x, int n, double L, double rmax) {
  CellList grid;
  grid.build(x, n, L, q.factor * 2 * rmax + q.reach + q.skin, q.subdivisions, CellList::Binning::width);
  return grid;
}

// Appends particle i's row (by neighbour cell, then index) to vn and its shifts to vs.
void append_full_row(const NeighborRequest& q, const CellList& grid, const double* x, const double* rad, double L,
                     double rmax, int i, std::vector<int>& vn, std::vector<std::int8_t>& vs) {
  const double factor = q.factor, reach = q.reach, skin = q.skin;
  const std::vector<int>& cell_start = grid.cell_start();
  const std::vector<int>& cell_part = grid.cell_particles();
  // With enough cells a side the periodic image follows from the wrap of the cell index; with
  // fewer, each distinct cell once, nearest image.
  const bool by_cell = grid.images_by_cell();
  const double xi = x[3 * i], yi = x[3 * i + 1], zi = x[3 * i + 2], ri = rad[i];
  const double ci = factor * (ri + rmax) + reach + skin;  // i's largest cutoff
  double local[3];
  const int c = grid.cell_of(x + 3 * i, local);
  grid.for_each_cell_near(c, local, ci, [&](int cc, int wx, int wy, int wz) {
    for (int b = cell_start[cc]; b < cell_start[cc + 1]; ++b) {
      const int j = cell_part[b];
      if (j == i) continue;
      double d[3] = {x[3 * j] - xi, x[3 * j + 1] - yi, x[3 * j + 2] - zi};
      int sh[3] = {-wx, -wy, -wz};
      if (!by_cell)
        for (int k = 0; k < 3; ++k) sh[k] = d[k] > 0.5 * L ? -1 : (d[k] < -0.5 * L ? 1 : 0);
      for (int k = 0; k < 3; ++k) d[k] += L * sh[k];
      const double cj = factor * (ri + rad[j]) + reach + skin;
      if (d[0] * d[0] + d[1] * d[1] + d[2] * d[2] >= cj * cj) continue;
      vn.push_back(j);
      for (int k = 0; k < 3; ++k) vs.push_back(static_cast<std::int8_t>(sh[k]));
    }
  });
}

// Each particle's row in a fixed order (by neighbour cell, then index): the threads fill
// contiguous particle ranges, concatenated in order, so the list does not depend on their number.
void build_full(const NeighborRequest& q, const double* x, const double* rad, int n, double L, double rmax,
                NeighborPairs& out) {
  const CellList grid = full_list_grid(q, x, n, L, rmax);
  const int nt = std::max(1, std::min(q.threads, n));
  std::vector<std::vector<int>> tn(nt);
  std::vector<std::vector<std::int8_t>> ts(nt);
  std::vector<int> count(n);
#pragma omp parallel num_threads(nt)
  {
    const int t = thread_id();
    const int i0 = static_cast<int>(static_cast<long>(n) * t / nt);
    const int i1 = static_cast<int>(static_cast<long>(n) * (t + 1) / nt);
    auto& vn = tn[t];
    auto& vs = ts[t];
    for (int i = i0; i < i1; ++i) {
      const std::size_t before = vn.size();
      append_full_row(q, grid, x, rad, L, rmax, i, vn, vs);
      count[i] = static_cast<int>(vn.size() - before);
    }
  }
  out.start.assign(n + 1, 0);
  for (int i = 0; i < n; ++i) out.start[i + 1] = out.start[i] + count[i];
  out.nbr.clear();
  out.shift.clear();
  out.nbr.reserve(out.start[n]);
  out.shift.reserve(3 * static_cast<std::size_t>(out.start[n]));
  for (int t = 0; t < nt; ++t) {
    out.nbr.insert(out.nbr.end(), tn[t].begin(), tn[t].end());
    out.shift.insert(out.shift.end(), ts[t].begin(), ts[t].end());
  }
}

}  // namespace

void build_neighbor_list(const NeighborRequest& q, const double* xyz, const double* r, int n, double box,
                         NeighborPairs& out) {
  const double rmax = n ? *std::max_element(r, r + n) : 0;
  if (q.list == NeighborRequest::List::half)
    build_half(q, xyz, r, n, box, rmax, out.pairs);
  else
    build_full(q, xyz, r, n, box, rmax, out);
}

}  // namespace sinter

namespace sinter {

void refresh_full_rows(const NeighborRequest& q, const double* xyz, const double* r, int n, double box,
                       const std::vector<int>& movers, NeighborPairs& list) {
  const double rmax = n ? *std::max_element(r, r + n) : 0;
  const CellList grid = full_list_grid(q, xyz, n, box, rmax);
  std::vector<char> moved(n, 0);
  for (int m : movers) moved[m] = 1;
  // The movers' rows searched anew (in mover order, serially: they are few).
  std::vector<int> mn, mstart{0};
  std::vector<std::int8_t> ms;
  for (int m : movers) {
    append_full_row(q, grid, xyz, r, box, rmax, m, mn, ms);
    mstart.push_back(static_cast<int>(mn.size()));
  }
  // The entries they give the other rows: (row, mover, shift seen from the row), by row, then mover.
  struct Extra {
    int row, mover;
    std::int8_t sh[3];
  };
  std::vector<Extra> extra;
  for (std::size_t a = 0; a < movers.size(); ++a)
    for (int e = mstart[a]; e < mstart[a + 1]; ++e) {
      const int j = mn[e];
      if (moved[j]) continue;
      extra.push_back({j, movers[a], {static_cast<std::int8_t>(-ms[3 * e]), static_cast<std::int8_t>(-ms[3 * e + 1]),
                                      static_cast<std::int8_t>(-ms[3 * e + 2])}});
    }
  std::stable_sort(extra.begin(), extra.end(), [](const Extra& u, const Extra& v) { return u.row < v.row; });
  NeighborPairs out;
  out.start.assign(n + 1, 0);
  out.nbr.reserve(list.nbr.size() + extra.size());
  out.shift.reserve(list.shift.size() + 3 * extra.size());
  std::size_t next_mover = 0, next_extra = 0;
  for (int i = 0; i < n; ++i) {
    if (moved[i]) {
      for (int e = mstart[next_mover]; e < mstart[next_mover + 1]; ++e) {
        out.nbr.push_back(mn[e]);
        for (int k = 0; k < 3; ++k) out.shift.push_back(ms[3 * e + k]);
      }
      ++next_mover;
    } else {
      for (int e = list.start[i]; e < list.start[i + 1]; ++e) {
        if (moved[list.nbr[e]]) continue;
        out.nbr.push_back(list.nbr[e]);
        for (int k = 0; k < 3; ++k) out.shift.push_back(list.shift[3 * static_cast<std::size_t>(e) + k]);
      }
      for (; next_extra < extra.size() && extra[next_extra].row == i; ++next_extra) {
        out.nbr.push_back(extra[next_extra].mover);
        for (int k = 0; k < 3; ++k) out.shift.push_back(extra[next_extra].sh[k]);
      }
    }
    out.start[i + 1] = static_cast<int>(out.nbr.size());
  }
  list.start = std::move(out.start);
  list.nbr = std::move(out.nbr);
  list.shift = std::move(out.shift);
}

}  // namespace sinter
