#include "sinter/neighbor_list.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>

#include "sinter/neighbor_search.hpp"

namespace sinter {

void NeighborList::build(const std::vector<Vec3>& x, const std::vector<double>& r, double box_m,
                         double contact_eta, double skin_m, int threads) {
  const double rmax = r.empty() ? 0 : *std::max_element(r.begin(), r.end());
  eta_ = contact_eta;
  skin_ = skin_m;
  rc_max_ = contact_eta * 2 * rmax;
  NeighborRequest q;
  q.list = NeighborRequest::List::half;
  q.factor = contact_eta;
  q.skin = skin_m;
  q.threads = threads;
  NeighborPairs built;
  built.pairs = std::move(pairs_);  // reuses the storage
  build_neighbor_list(q, x.empty() ? nullptr : x[0].data(), r.data(), static_cast<int>(x.size()), box_m, built);
  pairs_ = std::move(built.pairs);
  x_ref_ = x;
  box_ref_ = box_m;
  ++builds_;
}

bool NeighborList::needs_rebuild(const std::vector<Vec3>& x, double box_m) const {
  if (x.size() != x_ref_.size() || box_ref_ <= 0) return true;
  // Largest displacement since the build in fractional coordinates (minimum image in the unit cube).
  double dmax2 = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec3 df = minimum_image(x[i] / box_m - x_ref_[i] / box_ref_, 1.0);
    dmax2 = std::max(dmax2, df.squaredNorm());
  }
  const double lambda = box_m / box_ref_;
  // An unlisted pair had L_ref |dxi| >= rc + skin; now L |dxi'| >= lambda (rc + skin) - 2 L dmax.
  const double margin = lambda * skin_ - 2 * box_m * std::sqrt(dmax2);
  const double need = lambda < 1 ? rc_max_ * (1 - lambda) : 0.0;
  return margin <= need;
}

void NeighborList::find_contacts(const std::vector<Vec3>& x, const std::vector<double>& r,
                                 double box_m, std::vector<ContactGeometry>& out,
                                 int threads) const {
  const long np = static_cast<long>(pairs_.size());
  std::vector<std::vector<ContactGeometry>> part(threads);
#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num(), nt = omp_get_num_threads();
    auto& mine = part[tid];
    mine.reserve(np / nt / 2 + 16);
    const long k0 = np * tid / nt, k1 = np * (tid + 1) / nt;
    for (long k = k0; k < k1; ++k) {
      const auto [i, j] = pairs_[k];
      const Vec3 d = minimum_image(x[j] - x[i], box_m);
      const double cut = eta_ * (r[i] + r[j]);
      if (d.squaredNorm() < cut * cut) mine.push_back(pair_geometry(i, j, d));
    }
  }
  out.clear();
  for (auto& p : part) out.insert(out.end(), p.begin(), p.end());
}

void NeighborList::restore(Saved s) {
  pairs_ = std::move(s.pairs);
  x_ref_ = std::move(s.x_ref);
  box_ref_ = s.box_ref;
  eta_ = s.eta;
  skin_ = s.skin;
  rc_max_ = s.rc_max;
  builds_ = s.builds;
}

std::vector<ContactGeometry> brute_force_contacts(const std::vector<Vec3>& x,
                                                  const std::vector<double>& r, double box_m,
                                                  double contact_eta) {
  std::vector<ContactGeometry> out;
  const int n = static_cast<int>(x.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Vec3 d = minimum_image(x[j] - x[i], box_m);
      const double cut = contact_eta * (r[i] + r[j]);
      if (d.squaredNorm() < cut * cut) out.push_back({i, j, d, d.norm()});
    }
  return out;
}

}  // namespace sinter
