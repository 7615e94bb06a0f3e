#pragma once
// Verlet neighbour list with a skin, correct for any size mix and for a shrinking (or growing)
// box: pairs are kept with a per-pair cutoff eta (r_i + r_j) + skin, and the list is rebuilt
// when the largest non-affine displacement or the box strain since the build could let an
// unlisted pair come within eta (r_i + r_j) (see needs_rebuild()).
#include <cmath>
#include <vector>

#include "sinter/cell_list.hpp"
#include "sinter/types.hpp"

namespace sinter {

struct ContactGeometry {
  int i, j;      // i < j
  Vec3 d;        // x_j - x_i, minimum image
  double rij;    // |d|
};

// The pair (i, j) with separation d = x_j - x_i (minimum image): what find_contacts records, and
// what a saved contact set is rebuilt from (the same arithmetic, bit for bit).
inline ContactGeometry pair_geometry(int i, int j, const Vec3& d) { return {i, j, d, std::sqrt(d.squaredNorm())}; }

class NeighborList {
 public:
  void build(const std::vector<Vec3>& x, const std::vector<double>& r, double box_m,
             double contact_eta, double skin_m, int threads);
  bool needs_rebuild(const std::vector<Vec3>& x, double box_m) const;

  // Contacts r_ij < eta (r_i + r_j) among the listed pairs, in list order.
  void find_contacts(const std::vector<Vec3>& x, const std::vector<double>& r, double box_m,
                     std::vector<ContactGeometry>& out, int threads) const;

  const std::vector<std::pair<int, int>>& pairs() const { return pairs_; }
  long builds() const { return builds_; }

  // State needed to continue bitwise after a checkpoint.
  struct Saved {
    std::vector<std::pair<int, int>> pairs;
    std::vector<Vec3> x_ref;
    double box_ref = 0, eta = 0, skin = 0, rc_max = 0;
    long builds = 0;
  };
  Saved save() const { return {pairs_, x_ref_, box_ref_, eta_, skin_, rc_max_, builds_}; }
  void restore(Saved s);

 private:
  std::vector<std::pair<int, int>> pairs_;
  std::vector<Vec3> x_ref_;
  double box_ref_ = 0, eta_ = 0, skin_ = 0, rc_max_ = 0;
  long builds_ = 0;
};

// O(N^2) reference: every pair with r_ij < eta (r_i + r_j), sorted by (i, j).
std::vector<ContactGeometry> brute_force_contacts(const std::vector<Vec3>& x,
                                                  const std::vector<double>& r, double box_m,
                                                  double contact_eta);

}  // namespace sinter
