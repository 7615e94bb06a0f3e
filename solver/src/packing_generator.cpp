// Green-packing generator (MODEL.md section 8). Internally lengths are in units of the median
// radius R0, the repulsion stiffness and the particle mass are 1; the result is scaled to metres.
//
// Determinism: random numbers come from std::mt19937_64 (its sequence is fixed by the standard)
// through explicitly written distributions; forces use a full neighbour list (each particle sums
// its own pairs in a fixed order) and global sums are taken over fixed blocks, so a given seed
// gives bit-identical packings for any thread count.
#include "sinter/packing_generator.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <cstdint>
#include <limits>
#include <random>
#include <sstream>

#include "sinter/cell_list.hpp"
#include "sinter/neighbor_search.hpp"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace sinter {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  double uniform() { return static_cast<double>(g_() >> 11) * 0x1.0p-53; }  // [0, 1)
  // Marsaglia's polar method: written out because std::normal_distribution differs between
  // standard libraries.
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double u, v, s;
    do {
      u = 2 * uniform() - 1;
      v = 2 * uniform() - 1;
      s = u * u + v * v;
    } while (s >= 1 || s == 0);
    const double m = std::sqrt(-2 * std::log(s) / s);
    spare_ = v * m;
    has_spare_ = true;
    return u * m;
  }

 private:
  std::mt19937_64 g_;
  double spare_ = 0;
  bool has_spare_ = false;
};

// Particle state in reduced units; x, v, f interleaved xyz.
struct System {
  int n = 0;
  double L = 0;
  std::vector<double> x, v, f, r;
  std::vector<double> inv_r;  // 1 / r
  double rmax() const { return *std::max_element(r.begin(), r.end()); }
};

constexpr int kBlock = 1024;  // fixed summation blocks: sums independent of the thread count
constexpr int kSub = 2;       // neighbour-list cells per cutoff length (the cells out of range skipped)

// f.v, v.v, f.f in one pass, over fixed blocks (sums independent of the thread count).
struct Sums3 {
  double fv = 0, vv = 0, ff = 0;
};
Sums3 det_sums3(int n, int threads, const double* f, const double* v) {
  const int nb = (n + kBlock - 1) / kBlock;
  std::vector<Sums3> part(nb);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (int b = 0; b < nb; ++b) {
    Sums3 q;
    const int e = std::min(n, (b + 1) * kBlock);
    for (int i = b * kBlock; i < e; ++i) {
      q.fv += f[i] * v[i];
      q.vv += v[i] * v[i];
      q.ff += f[i] * f[i];
    }
    part[b] = q;
  }
  Sums3 s;
  for (const Sums3& q : part) {
    s.fv += q.fv;
    s.vv += q.vv;
    s.ff += q.ff;
  }
  return s;
}

// Full Verlet list (neighbor_search.hpp): every pair closer than factor (r_i + r_j) + reach +
// skin (reach: an absolute extra range, used by the extended attraction of step 3) at the
// particles' reference positions xref, stored for both particles, with the periodic image fixed
// when the pair was listed (positions are wrapped then).
struct NeighborList {
  NeighborPairs list;  // start, nbr, shift
  // The same pairs once each (the force pass computes a pair once): row i holds its entries with
  // j > i in full-row order; in_entry[in_start[j] ..) the half entries that name j, ascending.
  struct Half {
    std::vector<int> start, nbr, in_start, in_entry;
    std::vector<std::int8_t> shift;
  } half;
  std::vector<double> pair_force;  // the two-pass kernel's per-entry buffer (3 per half entry)
  std::vector<double> xref;
  double factor = -1, reach = 0, skin = 0;
  long builds = 0, refreshes = 0;

  NeighborRequest request(int threads) const {
    NeighborRequest q;
    q.list = NeighborRequest::List::full;
    q.factor = factor;
    q.reach = reach;
    q.skin = skin;
    q.subdivisions = kSub;
    q.threads = threads;
    return q;
  }

  void build(System& s, double factor_in, double reach_in, double skin_in, int threads) {
    factor = factor_in;
    reach = reach_in;
    skin = skin_in;
    ++builds;
    for (auto& xi : s.x) wrap(xi, s.L);
    xref = s.x;
    build_neighbor_list(request(threads), s.x.data(), s.r.data(), s.n, s.L, list);
    half_valid = false;
  }

  bool half_valid = false;
  // The half rows of the current list (made when a kernel asks for them).
  void ensure_half(int n) {
    if (half_valid) return;
    half_valid = true;
    half.start.assign(n + 1, 0);
    half.nbr.clear();
    half.shift.clear();
    half.in_start.assign(n + 1, 0);
    for (int i = 0; i < n; ++i) {
      for (int e = list.start[i]; e < list.start[i + 1]; ++e) {
        const int j = list.nbr[e];
        if (j <= i) continue;
        half.nbr.push_back(j);
        for (int k = 0; k < 3; ++k) half.shift.push_back(list.shift[3 * static_cast<std::size_t>(e) + k]);
        ++half.in_start[j + 1];
      }
      half.start[i + 1] = static_cast<int>(half.nbr.size());
    }
    for (int i = 0; i < n; ++i) half.in_start[i + 1] += half.in_start[i];
    half.in_entry.resize(half.nbr.size());
    std::vector<int> fill(half.in_start.begin(), half.in_start.end() - 1);
    for (std::size_t e = 0; e < half.nbr.size(); ++e) half.in_entry[fill[half.nbr[e]]++] = static_cast<int>(e);
    pair_force.resize(3 * half.nbr.size());
  }

  static void wrap(double& xi, double L) {
    xi -= L * std::floor(xi / L);
    if (!(xi < L)) xi = 0;  // rounding at the upper edge
  }

  double displacement2(const System& s, int i) const {
    double d2 = 0;
    for (int k = 0; k < 3; ++k) d2 += (s.x[3 * i + k] - xref[3 * i + k]) * (s.x[3 * i + k] - xref[3 * i + k]);
    return d2;
  }

  // Keeps the list valid for the cutoff needed. A pair left out was at least its cutoff +
  // margin apart at the reference positions and has closed in by at most the sum of its two
  // displacements since, so the list holds while the two largest displacements sum to less than
  // the margin. When they do not, the particles that moved more than a quarter of the margin get
  // new reference positions and rows (refresh_full_rows), or all do when they are many: in step
  // 2b one to twenty wandering particles set off a rebuild every ~17 iterations while the mean
  // moved 0.003-0.01 median radii.
  void ensure(System& s, double factor_needed, double reach_needed, double skin_in, int threads) {
    if (factor_needed > factor || reach_needed > reach || xref.empty()) {
      build(s, factor_needed, reach_needed, skin_in, threads);
      return;
    }
    const int nt = std::max(1, threads);
    std::vector<double> top(2 * nt, 0.0);  // per thread: the two largest squared displacements
#pragma omp parallel num_threads(nt)
    {
      int t = 0;
#ifdef _OPENMP
      t = omp_get_thread_num();
#endif
      double a = 0, b = 0;  // a >= b
#pragma omp for schedule(static)
      for (int i = 0; i < s.n; ++i) {
        const double d2 = displacement2(s, i);
        if (d2 > b) {
          b = d2 > a ? a : d2;
          a = std::max(a, d2);
        }
      }
      top[2 * t] = a;
      top[2 * t + 1] = b;
    }
    std::sort(top.begin(), top.end(), std::greater<double>());
    const double margin =
        skin + (reach - reach_needed) + (factor - factor_needed) * 2 * *std::min_element(s.r.begin(), s.r.end());
    if (std::sqrt(top[0]) + std::sqrt(top[1]) < margin) return;
    std::vector<int> movers;
    const double tau2 = 0.0625 * margin * margin;
    for (int i = 0; i < s.n; ++i)
      if (displacement2(s, i) > tau2) movers.push_back(i);
    if (movers.size() > static_cast<std::size_t>(s.n / kRefreshShare)) {
      build(s, factor_needed, reach_needed, skin_in, threads);
      return;
    }
    ++refreshes;
    for (int m : movers)
      for (int k = 0; k < 3; ++k) {
        wrap(s.x[3 * m + k], s.L);
        xref[3 * m + k] = s.x[3 * m + k];
      }
    refresh_full_rows(request(threads), xref.data(), s.r.data(), s.n, s.L, movers, list);
    half_valid = false;
  }
  static constexpr int kRefreshShare = 16;  // a full rebuild when more than 1 in this many moved
};

// Result of one force evaluation.
struct ForceSum {
  double max_overlap = 0;  // largest overlap / smaller (scaled) radius
  long contacts2 = 0;      // twice the number of eta-contacts
};

enum class Kernel {
  growth,  // repulsion of spheres of radius scale * r (step 2)
  attract  // attraction within the range plus repulsion and a contact dashpot (step 3; with the
           // weak hold force and no dashpot, the overlap removal)
};

struct KernelParams {
  Kernel kind = Kernel::attract;
  double scale = 1;       // growth: current radius scale
  double range = 0.5;     // attract: extra range, fraction of r_i + r_j
  double reach = 0;       // attract: extended range, absolute: acts while r_ij < max((1 + range)(r_i + r_j), r_i + r_j + reach)
  double attraction = 0;  // attract: force magnitude
  double dashpot = 0;     // attract: normal damping of overlapping pairs
  double eta = 1.008;
};

// The separation x_j + shift L - x_i of list entry e of particle i (its periodic image fixed in
// the entry) into d; returns |d|^2. Both kernels read their pairs through it.
inline double pair_separation(const double* x, int i, int j, const std::int8_t* shift, double L, double d[3]) {
  for (int k = 0; k < 3; ++k) d[k] = x[3 * j + k] - x[3 * i + k] + L * shift[k];
  return d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
}

// max(0, gap) without a branch, exact.
inline double positive_part(double gap) { return 0.5 * (gap + std::abs(gap)); }

// Step 2's kernel, one pass over the full rows: each pair's force twice (once per particle), in
// row order. Written without a branch on the pair distance (a pair outside contact has ov = 0):
// the branch was mispredicted for about a third of the pairs. One division per pair.
ForceSum growth_forces(System& s, const NeighborList& nl, const KernelParams& kp, int threads) {
  double maxov = 0;
  const double L = s.L, c_f = kp.scale;  // contact distance / (r_i + r_j)
  const double* x = s.x.data();
  const double* rad = s.r.data();
  const double* inv_rad = s.inv_r.data();
  double* f = s.f.data();
  const int* nbr = nl.list.nbr.data();
  const int* start = nl.list.start.data();
  const std::int8_t* sh = nl.list.shift.data();
#pragma omp parallel for num_threads(threads) schedule(static) reduction(max : maxov)
  for (int i = 0; i < s.n; ++i) {
    double fx = 0, fy = 0, fz = 0, mi = 0;
    const double ri = rad[i], inv_ri = inv_rad[i];
    for (int e = start[i]; e < start[i + 1]; ++e) {
      const int j = nbr[e];
      double d[3];
      const double r = std::sqrt(pair_separation(x, i, j, sh + 3 * e, L, d));
      const double ov = positive_part(c_f * (ri + rad[j]) - r);
      mi = std::max(mi, ov * std::max(inv_ri, inv_rad[j]));
      const double w = -ov / r;
      fx += w * d[0];
      fy += w * d[1];
      fz += w * d[2];
    }
    f[3 * i] = fx;
    f[3 * i + 1] = fy;
    f[3 * i + 2] = fz;
    maxov = std::max(maxov, mi);
  }
  ForceSum out;
  out.max_overlap = maxov / kp.scale;
  return out;
}

// Step 3's kernel (attraction, and the overlap removal with its hold force) in two passes: each
// pair's force once, over the half rows, into a per-entry buffer; then each particle sums its
// entries in a fixed order (its own half row, then the entries naming it), so the forces do not
// depend on the thread count. For this kernel's longer rows and heavier pair (dashpot, cutoff)
// that is 1.3x faster than the one pass over full rows; for step 2's light pair it is slower.
// The largest overlap and the contact count are taken over the pairs.
ForceSum attract_forces(System& s, NeighborList& nl, const KernelParams& kp, int threads) {
  nl.ensure_half(s.n);
  double maxov = 0;
  long c2 = 0;
  const double L = s.L, scale = kp.scale, reach = kp.reach, eta2 = kp.eta * kp.eta, attraction = kp.attraction,
               dashpot = kp.dashpot;
  const double cut_f = 1 + kp.range;
  const double cut_f2 = cut_f * cut_f;
  const double c_f = scale;  // contact distance / (r_i + r_j)
  const double* x = s.x.data();
  const double* v = s.v.data();
  const double* rad = s.r.data();
  const double* inv_rad = s.inv_r.data();
  double* f = s.f.data();
  const int* nbr = nl.half.nbr.data();
  const int* start = nl.half.start.data();
  const std::int8_t* sh = nl.half.shift.data();
  double* pf = nl.pair_force.data();
#pragma omp parallel num_threads(threads)
  {
#pragma omp for schedule(static) reduction(max : maxov) reduction(+ : c2)
    for (int i = 0; i < s.n; ++i) {
      double mi = 0;
      long zi = 0;
      const double ri = rad[i], inv_ri = inv_rad[i];
      for (int e = start[i]; e < start[i + 1]; ++e) {
        const int j = nbr[e];
        double d[3];
        const double r2 = pair_separation(x, i, j, sh + 3 * e, L, d);
        const double dx = d[0], dy = d[1], dz = d[2];
        const double rj = rad[j];
        const double rsum = ri + rj;
        const double rs2 = rsum * rsum;
        zi += r2 < eta2 * rs2;
        const double r = std::sqrt(r2);
        const double ov = positive_part(c_f * rsum - r);
        const double inv_r = 1 / r;
        double fmag = attraction - ov;  // along d: positive attracts
        {
          // Branch-free as well (the cutoff and the contact test were mispredicted for a large
          // share of the pairs): a pair past the cutoff gets a zero weight, and the dashpot on
          // the normal relative velocity (positive when separating) counts for overlapping pairs.
          const double vn = (v[3 * j] - v[3 * i]) * dx + (v[3 * j + 1] - v[3 * i + 1]) * dy +
                            (v[3 * j + 2] - v[3 * i + 2]) * dz;
          fmag += (ov > 0 ? dashpot : 0.0) * vn * inv_r;
          const double cut = std::max(cut_f * rsum, rsum + reach);
          fmag *= (reach > 0 ? r2 < cut * cut : r2 < cut_f2 * rs2) ? 1.0 : 0.0;
        }
        mi = std::max(mi, ov * std::max(inv_ri, inv_rad[j]));
        const double w = fmag * inv_r;
        pf[3 * e] = w * dx;
        pf[3 * e + 1] = w * dy;
        pf[3 * e + 2] = w * dz;
      }
      c2 += 2 * zi;
      maxov = std::max(maxov, mi);
    }
    const int* in_start = nl.half.in_start.data();
    const int* in_entry = nl.half.in_entry.data();
#pragma omp for schedule(static)
    for (int i = 0; i < s.n; ++i) {
      double fx = 0, fy = 0, fz = 0;
      for (int e = start[i]; e < start[i + 1]; ++e) {
        fx += pf[3 * e];
        fy += pf[3 * e + 1];
        fz += pf[3 * e + 2];
      }
      for (int k = in_start[i]; k < in_start[i + 1]; ++k) {
        const int e = in_entry[k];
        fx -= pf[3 * e];
        fy -= pf[3 * e + 1];
        fz -= pf[3 * e + 2];
      }
      f[3 * i] = fx;
      f[3 * i + 1] = fy;
      f[3 * i + 2] = fz;
    }
  }
  ForceSum out;
  out.max_overlap = maxov;
  out.contacts2 = c2;
  return out;
}

ForceSum compute_forces(System& s, NeighborList& nl, const KernelParams& kp, int threads) {
  return kp.kind == Kernel::growth ? growth_forces(s, nl, kp, threads) : attract_forces(s, nl, kp, threads);
}

double kernel_reach(const KernelParams& kp) { return kp.kind == Kernel::attract ? kp.reach : 0.0; }

double list_factor(const KernelParams& kp) {
  switch (kp.kind) {
    case Kernel::growth: return kp.scale;
    case Kernel::attract: return std::max(1 + kp.range, kp.eta);
  }
  return 1;
}

constexpr double kSkin = 0.3;
// Step 2b: rms force at which the inflation counts as relaxed, on the path and at its end. The
// end state matters only through the gaps it leaves, and step 3 sets Z afterwards: 1e-5 took
// 4-8x the iterations of 1e-4 (often hitting the budget) for the same Z histograms.
constexpr double kInflationPathForceTol = 1e-3;
// After the path, relaxed on through these rms forces until the overlap removal leaves Z below
// Z0 - gap_trigger. Always relaxing to 1e-4 (then 1e-5 if needed) spent ~4,700 iterations at
// 56,000 mono spheres going from 1e-3 to 1e-4; there Z after the removal was 3.91 at 1e-3, 3.03
// at 3e-4 and 2.51 at 1e-4 (Z0 = 4 needs 3): the ladder stops at the first rung that suffices,
// and its rungs are close because a removal costs far less than a rung.
constexpr double kInflationForceLadder[] = {1e-3, 5e-4, 3e-4, 2e-4, 1.5e-4, 1e-4, 7e-5, 5e-5, 3e-5, 2e-5, 1e-5};
constexpr double kInflationIncrement = 0.01;  // largest radius-scale increment of step 2b

struct RelaxResult {
  bool converged = false;
  long iterations = 0;
  ForceSum last;
};

// FIRE minimisation (Bitzek et al. 2006) of the purely repulsive kernels until the largest
// overlap fraction is below `tol`, or (force_tol > 0) the rms force is below force_tol.
// FIRE's own state, for a minimisation continued over several calls (the step-2b ladder: a
// restart at dt0 with the velocities zeroed would lose the inertia built up on the way).
struct FireState {
  bool started = false;
  double dt = 0, alpha = 0;
  int n_pos = 0;
};

RelaxResult fire_relax(System& s, NeighborList& nl, const KernelParams& kp, double tol, long max_iter,
                       int threads, double force_tol = 0, FireState* carry = nullptr) {
  const double dt0 = 0.05, dt_max = 0.3, f_inc = 1.1, f_dec = 0.5, alpha0 = 0.1, f_alpha = 0.99;
  const int n_min = 5;
  double dt = dt0, alpha = alpha0;
  int n_pos = 0;
  if (carry && carry->started) {
    dt = carry->dt;
    alpha = carry->alpha;
    n_pos = carry->n_pos;
  } else {
    std::fill(s.v.begin(), s.v.end(), 0.0);
  }
  struct Save {  // hands the state back on every return
    FireState* to;
    const double &dt, &alpha;
    const int& n_pos;
    ~Save() {
      if (to) *to = FireState{true, dt, alpha, n_pos};
    }
  } save{carry, dt, alpha, n_pos};
  RelaxResult res;
  const int n3 = 3 * s.n;
  for (long it = 0; it < max_iter; ++it) {
    nl.ensure(s, list_factor(kp), kernel_reach(kp), kSkin, threads);
    res.last = compute_forces(s, nl, kp, threads);
    res.iterations = it + 1;
    if (res.last.max_overlap < tol) {
      res.converged = true;
      return res;
    }
    const Sums3 sums = det_sums3(n3, threads, s.f.data(), s.v.data());
    const double P = sums.fv, vv = sums.vv, ff = sums.ff;
    if (force_tol > 0 && ff < force_tol * force_tol * s.n) {
      res.converged = true;
      return res;
    }
    if (P > 0) {
      if (++n_pos > n_min) {
        dt = std::min(dt * f_inc, dt_max);
        alpha *= f_alpha;
      }
    } else {
      n_pos = 0;
      dt *= f_dec;
      alpha = alpha0;
#pragma omp parallel for num_threads(threads) schedule(static)
      for (int k = 0; k < n3; ++k) {
        s.x[k] -= 0.5 * dt * s.v[k];
        s.v[k] = 0;
      }
    }
    const double mix = ff > 0 ? alpha * std::sqrt(vv / ff) : 0;
#pragma omp parallel for num_threads(threads) schedule(static)
    for (int k = 0; k < n3; ++k) {
      double vk = s.v[k] + dt * s.f[k];
      vk = (1 - alpha) * vk + mix * s.f[k];
      s.v[k] = vk;
      s.x[k] += dt * vk;
    }
  }
  return res;
}

// Step 1: random sequential placement of spheres of half radius, largest first. The placed
// spheres are binned on the list grid's cells (edge >= the largest sum of two half radii), each
// cell's spheres in placement order; a trial point is rejected when any lies within reach.
void place_half_radii(System& s, Rng& rng) {
  CellList grid;
  grid.build(nullptr, 0, s.L, s.rmax(), 1, CellList::Binning::width);
  std::vector<std::vector<int>> placed(static_cast<std::size_t>(grid.cells_per_side()) * grid.cells_per_side() *
                                       grid.cells_per_side());
  std::vector<int> order(s.n);
  for (int i = 0; i < s.n; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return s.r[a] > s.r[b]; });
  const long max_attempts = 1000000;
  for (int i : order) {
    bool done = false;
    for (long attempt = 0; attempt < max_attempts && !done; ++attempt) {
      double p[3];
      for (int k = 0; k < 3; ++k) p[k] = rng.uniform() * s.L;
      const int c = grid.cell_of(p);
      bool ok = true;
      grid.for_each_cell_near(c, nullptr, CellList::kAllCells, [&](int cc, int, int, int) {
        if (!ok) return;
        for (int j : placed[cc]) {
          double d2 = 0;
          for (int k = 0; k < 3; ++k) {
            double d = s.x[3 * j + k] - p[k];
            d -= s.L * std::nearbyint(d / s.L);
            d2 += d * d;
          }
          const double c2 = 0.5 * (s.r[i] + s.r[j]);
          if (d2 < c2 * c2) {
            ok = false;
            return;
          }
        }
      });
      if (!ok) continue;
      for (int k = 0; k < 3; ++k) s.x[3 * i + k] = p[k];
      placed[c].push_back(i);
      done = true;
    }
    if (!done) throw UnreachablePacking("packing generator: random placement at half radii failed", 0);
  }
}

// Reorders particles by cell (memory locality for the force loops).
void spatial_sort(System& s) {
  std::vector<Vec3> pos(s.n);
  for (int i = 0; i < s.n; ++i) pos[i] = Vec3(s.x[3 * i], s.x[3 * i + 1], s.x[3 * i + 2]);
  CellList cells;
  cells.build(pos, s.L, std::min(0.5 * s.L, 2 * s.rmax()));
  const auto& order = cells.cell_particles();
  System t = s;
  for (int a = 0; a < s.n; ++a) {
    const int i = order[a];
    t.r[a] = s.r[i];
    t.inv_r[a] = s.inv_r[i];
    for (int k = 0; k < 3; ++k) t.x[3 * a + k] = s.x[3 * i + k];
  }
  s = std::move(t);
}

std::string fmt_double(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

Configuration to_configuration(const System& s, double R0) {
  Configuration c;
  c.box_m = s.L * R0;
  c.position_m.resize(s.n);
  c.radius_m.resize(s.n);
  for (int i = 0; i < s.n; ++i) {
    Vec3 p(s.x[3 * i], s.x[3 * i + 1], s.x[3 * i + 2]);
    for (int k = 0; k < 3; ++k) p[k] -= s.L * std::floor(p[k] / s.L);
    c.position_m[i] = p * R0;
    for (int k = 0; k < 3; ++k)
      if (!(c.position_m[i][k] < c.box_m)) c.position_m[i][k] = 0;  // rounding at the upper edge
    c.radius_m[i] = s.r[i] * R0;
  }
  return c;
}

double mean_z_of(const ForceSum& fs, int n) { return static_cast<double>(fs.contacts2) / n; }

}  // namespace

void validate_packing_params(const PackingParams& p) {
  auto bad = [](const std::string& what) { throw InputError("packing parameters: " + what); };
  if (p.n_particles < 2) bad("n_particles must be at least 2");
  if (p.n_particles > 100000000) bad("n_particles above 1e8 is not supported");
  if (!(p.density > 0 && p.density < 0.74)) bad("density must be in (0, 0.74)");
  if (!(p.target_z >= 0 && p.target_z <= 12)) bad("target_z must be in [0, 12]");
  if (!(p.median_radius_m > 0 && std::isfinite(p.median_radius_m))) bad("median_radius_m must be positive");
  if (p.distribution == SizeDistribution::lognormal) {
    if (!(p.sigma_ln > 0 && p.sigma_ln < 2)) bad("sigma_ln must be in (0, 2)");
    if (!(p.truncation_sigma > 0 && p.truncation_sigma <= 10)) bad("truncation_sigma must be in (0, 10]");
  }
  if (!(p.contact_eta >= kMinContactEta && p.contact_eta <= kMaxContactEta))
    bad("contact_eta must be in [1, 1.2]");
  if (p.threads < 1) bad("threads must be at least 1");
  if (!(p.density_tolerance > 0) || !(p.z_tolerance > 0) || !(p.max_overlap_fraction > 0))
    bad("tolerances must be positive");
  if (!(p.growth_envelope >= 0 && p.growth_envelope < 0.5)) bad("growth_envelope must be in [0, 0.5)");
  if (!(p.attraction_range >= p.contact_eta - 1 && p.attraction_range <= 2))
    bad("attraction_range must be in [contact_eta - 1, 2]");
  if (!(p.attraction_force > 0 && p.attraction_force < 0.1)) bad("attraction_force must be in (0, 0.1)");
  if (p.max_iterations < 1) bad("max_iterations must be positive");
  if (!(p.gap_envelope >= 0 && p.gap_envelope <= 0.1)) bad("gap_envelope must be in [0, 0.1]");
  if (!(p.gap_trigger >= 0 && p.gap_trigger <= 12)) bad("gap_trigger must be in [0, 12]");
  if (!(p.attraction_shell == 0 || (p.attraction_shell > 0 && p.attraction_shell < p.contact_eta - 1)))
    bad("attraction_shell must be 0 or in (0, contact_eta - 1)");
  if (!(p.attraction_reach >= 0 && p.attraction_reach <= 10)) bad("attraction_reach must be in [0, 10]");
  if (!(p.removal_hold_force >= 0 && p.removal_hold_force < p.attraction_force))
    bad("removal_hold_force must be in [0, attraction_force)");
  if (!(p.step3_dt > 0 && p.step3_dt <= 0.4)) bad("step3_dt must be in (0, 0.4] (stability)");
  if (!(p.step3_damping >= 0 && p.step3_damping < 10)) bad("step3_damping must be in [0, 10)");
  if (p.growth_relax_budget < 10) bad("growth_relax_budget must be at least 10");
  if (!(p.min_growth_increment > 0 && p.min_growth_increment <= 0.02))
    bad("min_growth_increment must be in (0, 0.02]");
}

std::vector<double> draw_radii_m(const PackingParams& p) {
  validate_packing_params(p);
  std::vector<double> r(static_cast<std::size_t>(p.n_particles), p.median_radius_m);
  if (p.distribution == SizeDistribution::mono) return r;
  Rng rng(p.seed);
  for (auto& ri : r) {
    double z;
    do z = rng.normal();
    while (std::abs(z) > p.truncation_sigma);
    ri = p.median_radius_m * std::exp(p.sigma_ln * z);
  }
  return r;
}

CoordinationStats coordination_stats(const Configuration& c, double eta) {
  CoordinationStats st;
  const int n = static_cast<int>(c.size());
  std::vector<int> z(n, 0);
  if (n == 0) return st;
  const double rmax = *std::max_element(c.radius_m.begin(), c.radius_m.end());
  auto visit = [&](int i, int j, const Vec3& d) {
    const double rs = c.radius_m[i] + c.radius_m[j];
    const double r = d.norm();
    if (r < eta * rs) {
      ++z[i];
      ++z[j];
    }
    if (r < rs) st.max_overlap_fraction = std::max(st.max_overlap_fraction, (rs - r) / std::min(c.radius_m[i], c.radius_m[j]));
  };
  const double cut = std::max(eta, 1.0) * 2 * rmax;
  if (cut <= 0.5 * c.box_m) {
    CellList cells;
    cells.build(c.position_m, c.box_m, cut);
    cells.for_each_pair(c.position_m, visit);
  } else {  // tiny boxes: all pairs, nearest image
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) visit(i, j, minimum_image(c.position_m[j] - c.position_m[i], c.box_m));
  }
  long total = 0;
  int zmax = 0;
  for (int v : z) {
    total += v;
    zmax = std::max(zmax, v);
  }
  st.histogram.assign(zmax + 1, 0);
  for (int v : z) ++st.histogram[v];
  st.mean_z = static_cast<double>(total) / n;
  return st;
}

namespace {

// The state of one generation, handed from step to step (each step a function below).
struct Generation {
  const PackingParams& p;
  const std::function<void(const PackingProgress&)>& progress;
  const Clock::time_point t_start = Clock::now();
  const int threads;
  const double R0;           // the length unit: the median radius
  const double tol_overlap;  // what overlap removal aims at
  const double z_goal;
  System s;         // the state the steps work on
  NeighborList nl;  // its list
  KernelParams grow, att, rep;  // step 2 (and 2b), step 3, overlap removal

  // step 2
  double scale = 0.5;    // radius scale the growth reached
  long grow_iters = 0;   // with step 2b's
  System saved;          // the last converged growth state
  double jammed_at = 0;  // the increment at which the growth jammed, its state kept for step 2b
  // step 2b
  double inflated_to = 0, t_inflation = 0;  // 0: no soft inflation
  long inflation_iters = 0;
  // overlap removal, in every step
  long removal_iters = 0;
  double t_removal = 0;
  // step 3 and its trials
  long it = 0, trials = 0, extended_at = -1;
  double z_max_seen = -1, best_z = -1, best_dev = std::numeric_limits<double>::infinity();
  bool accepted = false;
  System result, best;
  // timings (seconds since t_start) at the ends of steps 1, 2 (with 2b) and 3
  double t1 = 0, t2 = 0, t3 = 0, t_removal_growth = 0;

  Generation(const PackingParams& params, const std::function<void(const PackingProgress&)>& progress_in)
      : p(params),
        progress(progress_in),
        threads(params.threads),
        R0(params.median_radius_m),
        tol_overlap(0.2 * params.max_overlap_fraction),
        z_goal(params.target_z) {
    grow.kind = Kernel::growth;
    grow.eta = p.contact_eta;
    att.kind = Kernel::attract;
    att.range = p.attraction_range;
    att.attraction = p.attraction_force;
    att.dashpot = 0.5;
    att.eta = p.contact_eta;
    // Overlap removal keeps a weak pull: without it the squeezed contacts spring open (at high
    // density the removal then loses ~1 in Z); with it they settle at overlaps ~ hold / stiffness.
    rep = att;
    rep.attraction = p.removal_hold_force;
    rep.dashpot = 0;
  }

  void report(int stage, long iteration, double z, double ov) const {
    if (progress) progress(PackingProgress{stage, iteration, z, ov});
  }

  // Overlap removal in place, returning the Z it ends with (NaN when it does not converge).
  double remove_overlaps(System& sys) {
    const auto t0 = Clock::now();
    NeighborList own;
    RelaxResult rr = fire_relax(sys, own, rep, tol_overlap, 200000, threads);
    removal_iters += rr.iterations;
    t_removal += seconds_since(t0);
    if (!rr.converged) return std::numeric_limits<double>::quiet_NaN();
    return mean_z_of(rr.last, sys.n);
  }

  // A trial outside the window but this close to Z0 is kept, and taken when no trial lands in
  // the window: in small samples Z after removal is not monotone over the snapshots (400
  // particles: 3.66, 3.86, 4.09, 3.90, 4.03 around Z0 = 4), so bisection can run out of them.
  static constexpr double kBestTrialWindow = 0.8;
  double z_window() const { return 0.6 * p.z_tolerance; }

  // Overlap removal on a copy; keeps the best trial and accepts one inside the window. Returns
  // the Z after removal (infinity when the removal does not converge).
  double trial_at(const System& from) {
    System trial = from;
    const double zf = remove_overlaps(trial);
    ++trials;
    report(4, it, zf, 0);
    if (std::isfinite(zf) && std::abs(zf - z_goal) < best_dev) {
      best_dev = std::abs(zf - z_goal);
      best_z = zf;
      if (best_dev <= kBestTrialWindow * p.z_tolerance) best = trial;
    }
    if (std::isfinite(zf) && std::abs(zf - z_goal) <= z_window()) {
      result = std::move(trial);
      accepted = true;
    }
    return std::isfinite(zf) ? zf : std::numeric_limits<double>::infinity();
  }
};

// The radii in median radii, the box for the density, zero motion; refuses a box too small
// for the interaction range.
void set_up_system(Generation& g) {
  const PackingParams& p = g.p;
  System& s = g.s;
  s.n = static_cast<int>(p.n_particles);
  s.r = draw_radii_m(p);
  for (auto& ri : s.r) ri /= g.R0;
  for (double ri : s.r) s.inv_r.push_back(1 / ri);
  double vol = 0;
  for (double ri : s.r) vol += 4.0 / 3.0 * kPi * ri * ri * ri;
  s.L = std::cbrt(vol / p.density);
  s.x.assign(3 * s.n, 0);
  s.v.assign(3 * s.n, 0);
  s.f.assign(3 * s.n, 0);
  const double list_reach = (1 + std::max(p.attraction_range, p.growth_envelope)) * 2 * s.rmax() + kSkin;
  if (list_reach > 0.5 * s.L)
    throw InputError("packing parameters: too few particles (" + std::to_string(s.n) +
                     ") for the interaction range: the box must exceed twice " + fmt_double(list_reach) +
                     " median radii; use more particles");
}

// Step 1: random sequential placement at half radii, then the particles sorted by cell.
void place(Generation& g) {
  Rng rng(g.p.seed ^ 0x9E3779B97F4A7C15ULL);
  g.report(1, 0, 0, 0);
  place_half_radii(g.s, rng);
  spatial_sort(g.s);
  g.t1 = seconds_since(g.t_start);
}

// Step 2: grow the radius scale from 1/2 to 1 + envelope in increments, relaxing after each.
void grow(Generation& g) {
  const PackingParams& p = g.p;
  System& s = g.s;
  const double scale_target = 1 + p.growth_envelope;
  double inc = 0.02;
  g.saved = s;
  while (g.scale < scale_target) {
    const double next = std::min(scale_target, g.scale * (1 + inc));
    g.grow.scale = next;
    RelaxResult rr = fire_relax(s, g.nl, g.grow, 1e-3, p.growth_relax_budget, g.threads);
    g.grow_iters += rr.iterations;
    g.report(2, g.grow_iters, 0, rr.last.max_overlap);
    if (rr.converged) {
      g.scale = next;
      g.saved = s;
      // Slow relaxation means jamming is near; past the contact band (Z = 0) that is enough.
      if (g.scale >= p.contact_eta + 0.002 && rr.iterations > 1000) break;
      continue;
    }
    // Jammed inside the contact band: creeping on in ever smaller increments is slow (tens of
    // thousands of iterations at 56,000 particles), Z would stay high, and the soft inflation
    // (step 2b) takes over. The jammed state is kept: relaxing it is the inflation's own
    // work, with the same kernel.
    if (p.gap_envelope > 0 && g.scale < p.contact_eta) {
      g.jammed_at = next;
      break;
    }
    s = g.saved;  // jammed at this increment: retry smaller, stop when the increments are tiny
    g.nl.xref.clear();
    inc *= 0.5;
    // Once the gaps exceed the contact band (Z = 0 after growth) growing further buys nothing.
    if (g.scale >= p.contact_eta + 0.002 || inc < p.min_growth_increment) break;
  }
}

// Step 2b, soft inflation: when the hard growth jammed short of the full radii, or left the
// mean Z so high that step 3 has no room (dense mono packings: Z ~ 6.5 at 0.630), the
// repulsion is extended to (1 + gap_envelope)(r_i + r_j) and relaxed to force balance, the
// inflated spheres overlapping each other. The true spheres then keep gaps of up to the
// envelope, spread fairly evenly, and the overlaps of the true spheres it leaves are removed.
// Ends step 2: the state step 3 starts from.
void inflate(Generation& g) {
  const PackingParams& p = g.p;
  System& s = g.s;
  double z_grown = std::numeric_limits<double>::quiet_NaN();
  if (g.scale >= 1) {
    System t = g.saved;  // the last converged growth state
    z_grown = g.remove_overlaps(t);
  }
  const bool crowded = !(z_grown <= g.z_goal - p.gap_trigger);
  if (p.gap_envelope > 0 && crowded) {
    const auto t_2b = Clock::now();
    const long iters_before = g.grow_iters;
    const double target = 1 + p.gap_envelope;
    double sc = g.jammed_at > 0 ? g.jammed_at : g.scale;
    // Equal increments of at most kInflationIncrement up to the target.
    const int steps = std::max(1, static_cast<int>(std::ceil((target - sc) / kInflationIncrement - 1e-9)));
    const double inc = (target - sc) / steps;
    for (int k = 1; k <= steps; ++k) {
      sc = k == steps ? target : sc + inc;
      g.grow.scale = sc;
      // The increments are only a path: relaxed loosely.
      RelaxResult rr = fire_relax(s, g.nl, g.grow, 0, 10 * p.growth_relax_budget, g.threads, kInflationPathForceTol);
      g.grow_iters += rr.iterations;
      g.report(2, g.grow_iters, 0, rr.last.max_overlap);
    }
    const double t_removal_before = g.t_removal;
    System relaxed;
    double z_inflated = std::numeric_limits<double>::quiet_NaN();
    FireState ladder;  // one minimisation down the ladder, paused at each rung
    for (double ftol : kInflationForceLadder) {
      if (ftol < kInflationPathForceTol) {
        RelaxResult rr = fire_relax(s, g.nl, g.grow, 0, 10 * p.growth_relax_budget, g.threads, ftol, &ladder);
        g.grow_iters += rr.iterations;
        g.report(2, g.grow_iters, 0, rr.last.max_overlap);
      }
      relaxed = s;
      z_inflated = g.remove_overlaps(relaxed);
      if (z_inflated <= g.z_goal - p.gap_trigger) break;
    }
    s = std::move(relaxed);
    g.inflated_to = sc;
    g.inflation_iters = g.grow_iters - iters_before;
    g.t_inflation = seconds_since(t_2b) - (g.t_removal - t_removal_before);
    if (!std::isfinite(z_inflated))
      throw UnreachablePacking("packing: overlap removal after the soft inflation did not converge at density " +
                                   fmt_double(p.density) + " (closest Z: none, no packing made)",
                               0);
    g.nl.xref.clear();
  } else if (g.scale < 1) {
    throw UnreachablePacking("packing: the growth step jammed at " + fmt_double(g.scale) +
                                 " of the full radii; density " + fmt_double(p.density) +
                                 " cannot be reached by this protocol (closest Z: none, no packing made)",
                             0);
  }
  if (g.inflated_to == 0 && g.jammed_at > 0) s = g.saved;  // no inflation: on from the last converged growth
  g.t2 = seconds_since(g.t_start);
  g.t_removal_growth = g.t_removal;
}

// Step 3's course: the snapshots near the goal (so that an overshoot can be undone by
// bisection over them) and the windows that detect a creeping or stalled Z.
struct Attraction {
  struct Snap {
    double z;
    long it;
    System sys;
  };
  std::vector<Snap> ring;
  static constexpr std::size_t kRingMax = 48;
  static constexpr int kSnapEvery = 10;  // and whenever Z rose by 0.02 since the last snapshot
  double snap_z = -1;
  long stall_since = 0, window_start = 0, creep_window_start = 0;
  double z_at_window = -1, z_at_creep_window = -1;
  // Iteration counts, tuned at dt = 0.2 and kept at 0.3. Scaled by 0.2 / dt (the same simulated
  // time) they started the extended pull in one setup-2 sample of three at Z0 = 6 (mean Z at
  // density 0.80 then 0.3 higher in its runs) and saved only 1.5 of 25 s in setup 4 at Z0 = 6.
  static constexpr long kCreepWindow = 500, kCreepHorizon = 1000, kStallWindow = 3000, kSaturation = 20000;
  double reach_cap = 0;  // the extended reach, capped so that the neighbour list fits the box
  double loss = 0;       // Z lost by overlap removal at the last trial
};

// Detects a creeping or stalled Z at iteration g.it and strengthens the pull: first the
// extended attraction, then doubling the force.
void adapt_pull(Generation& g, Attraction& a) {
  const PackingParams& p = g.p;
  // Z creeps: at the rate of the last short window the goal is more than kCreepHorizon
  // iterations away (12,000 particles at 0.631: Z 5.67 -> 5.95 from 1,000 to 5,000
  // iterations; the extended pull gains the rest in ~500). That starts the extended pull.
  bool creeping = false;
  if (g.it - a.creep_window_start >= Attraction::kCreepWindow) {
    const double gain = g.z_max_seen - a.z_at_creep_window, need = g.z_goal + a.loss - g.z_max_seen;
    creeping = need * Attraction::kCreepWindow > Attraction::kCreepHorizon * std::max(gain, 0.0);
    a.creep_window_start = g.it;
    a.z_at_creep_window = g.z_max_seen;
  }
  // Z stalls (less than 0.03 gained in a window of 3000 iterations): pull harder.
  bool stalled = false;
  if (g.it - a.window_start >= Attraction::kStallWindow) {
    stalled = g.z_max_seen < a.z_at_window + 0.03;
    a.window_start = g.it;
    a.z_at_window = g.z_max_seen;
  }
  if ((creeping || stalled) && g.extended_at < 0 && (p.attraction_shell > 0 || p.attraction_reach > 0)) {
    // Dense packings, high Z0: extended attraction. The pull reaches further, and the
    // repulsion starts a little outside contact, so that squeezed contacts stay inside the
    // contact band and the overlap removal afterwards has little to undo.
    g.extended_at = g.it;
    g.att.scale = 1 + p.attraction_shell;
    g.att.reach = a.reach_cap;
    g.att.attraction = p.attraction_force;
    g.nl.xref.clear();
    a.stall_since = g.it;
  } else if (stalled && g.att.attraction < 8 * p.attraction_force) {
    g.att.attraction *= 2;  // pull harder (the overlap removal undoes the extra squeeze)
    a.stall_since = g.it;
  }
}

enum class TrialOutcome { accepted, resume, stop };

// Z under attraction reached the goal plus the expected loss: a trial of the overlap removal,
// and on an overshoot bisection over the snapshots; on no hit, back to the last snapshot below
// the goal with a weaker pull (resume), or stop when there is none.
TrialOutcome try_goal(Generation& g, Attraction& a, double z) {
  const double zf = g.trial_at(g.s);
  if (g.accepted) return TrialOutcome::accepted;
  if (zf < g.z_goal) {
    a.loss = z - zf;
    a.ring.clear();  // everything so far is below the goal
    a.ring.push_back({z, g.it, g.s});
    return TrialOutcome::resume;
  }
  // Overshoot: bisect over the snapshots (the first one is below the goal, or unknown).
  std::size_t lo = 0, hi = a.ring.size();
  while (hi - lo > 1 && !g.accepted) {
    const std::size_t mid = (lo + hi) / 2;
    if (g.trial_at(a.ring[mid].sys) < g.z_goal)
      lo = mid;
    else
      hi = mid;
  }
  if (g.accepted) return TrialOutcome::accepted;
  // Nothing below the goal to go back to (the only snapshot is the state that overshot):
  // Z only grows from here.
  if (a.ring.empty() || a.ring[lo].it == g.it) return TrialOutcome::stop;
  // Z jumps across the window between snapshots: resume from the last one below, slower.
  g.s = a.ring[lo].sys;
  a.loss = std::max(0.0, a.ring[lo].z - g.z_goal) + 0.5 * g.z_window();
  a.ring.clear();
  g.nl.xref.clear();
  g.att.attraction *= 0.5;
  return TrialOutcome::resume;
}

// Step 3: damped dynamics under the attraction until a trial of the overlap removal lands Z
// in the window around Z0; throws UnreachablePacking when none does.
void attract(Generation& g) {
  const PackingParams& p = g.p;
  System& s = g.s;
  g.nl.xref.clear();
  std::fill(s.v.begin(), s.v.end(), 0.0);
  const double dt = p.step3_dt, damping = p.step3_damping;
  {
    // Z after growth: when already above the goal, the attraction cannot lower it.
    const double z_now = g.trial_at(s);
    if (!g.accepted && z_now > g.z_goal)
      throw UnreachablePacking("packing: mean Z after growth is already " + fmt_double(z_now) + " > Z0 = " +
                                   fmt_double(g.z_goal) + " at density " + fmt_double(p.density) +
                                   " (growth jammed at " + fmt_double(g.scale) +
                                   " of the radii); closest Z reached: " + fmt_double(z_now),
                               z_now);
  }
  Attraction a;
  a.reach_cap = std::max(
      0.0, std::min(p.attraction_reach, 0.999 * (0.5 * s.L - kSkin - list_factor(g.att) * 2 * s.rmax())));
  const int n3 = 3 * s.n;
  while (!g.accepted) {
    if (g.it >= p.max_iterations || g.trials > 150) break;
    g.nl.ensure(s, list_factor(g.att), kernel_reach(g.att), kSkin, g.threads);
    const ForceSum fs = compute_forces(s, g.nl, g.att, g.threads);
    const double z = mean_z_of(fs, s.n);
    if (g.it % 200 == 0) g.report(3, g.it, z, fs.max_overlap);
    if (z > g.z_max_seen + 0.01) {
      g.z_max_seen = z;
      a.stall_since = g.it;
    }
    adapt_pull(g, a);
    if (g.it - a.stall_since > Attraction::kSaturation) break;  // no growth of Z even at the strongest pull: saturated
    if ((g.it % Attraction::kSnapEvery == 0 || z >= a.snap_z + 0.02) && z >= g.z_goal - 1) {
      if (a.ring.size() == Attraction::kRingMax) a.ring.erase(a.ring.begin());
      a.ring.push_back({z, g.it, s});
      a.snap_z = z;
    }
    if (z >= g.z_goal + a.loss) {
      if (try_goal(g, a, z) == TrialOutcome::resume) continue;
      break;
    }
#pragma omp parallel for num_threads(g.threads) schedule(static)
    for (int k = 0; k < n3; ++k) {
      s.v[k] = (s.v[k] + dt * s.f[k]) / (1 + damping * dt);
      s.x[k] += dt * s.v[k];
    }
    ++g.it;
  }
  if (!g.accepted) g.trial_at(s);  // the Z where the attraction stopped, for the message (or a late hit)
  if (!g.accepted && g.best.n > 0) {
    g.result = std::move(g.best);
    g.accepted = true;
  }
  if (!g.accepted) {
    throw UnreachablePacking("packing: mean Z0 = " + fmt_double(g.z_goal) + " not reached at density " +
                                 fmt_double(p.density) + " within " + std::to_string(g.it) +
                                 " attraction iterations (Z under attraction, before overlap removal, peaked at " +
                                 fmt_double(g.z_max_seen) + "); closest Z reached: " + fmt_double(g.best_z),
                             g.best_z);
  }
  g.t3 = seconds_since(g.t_start);
}

// The accepted state in metres, checked against the acceptance tolerances with the exact
// contact count; throws UnreachablePacking when outside.
Configuration checked_result(const Generation& g, CoordinationStats& st) {
  const PackingParams& p = g.p;
  Configuration c = to_configuration(g.result, g.R0);
  st = coordination_stats(c, p.contact_eta);
  const double rho = c.density();
  if (std::abs(rho - p.density) > p.density_tolerance || std::abs(st.mean_z - g.z_goal) > p.z_tolerance ||
      st.max_overlap_fraction > p.max_overlap_fraction)
    throw UnreachablePacking("packing: final check failed (density " + fmt_double(rho) + ", Z " +
                                 fmt_double(st.mean_z) + ", largest overlap " +
                                 fmt_double(st.max_overlap_fraction) + "); closest Z reached: " +
                                 fmt_double(st.mean_z),
                             st.mean_z);
  return c;
}

// Metadata: parameters, achieved statistics, timings.
void write_metadata(const Generation& g, const CoordinationStats& st, Configuration& c) {
  const PackingParams& p = g.p;
  auto& m = c.meta;
  m["generator"] = "sinter green packing (three-step)";
  m["model_version"] = SINTER_MODEL_VERSION;
  m["param.n_particles"] = std::to_string(p.n_particles);
  m["param.density"] = fmt_double(p.density);
  m["param.target_z"] = fmt_double(p.target_z);
  m["param.distribution"] = p.distribution == SizeDistribution::mono ? "mono" : "lognormal";
  m["param.median_radius_m"] = fmt_double(p.median_radius_m);
  m["param.sigma_ln"] = fmt_double(p.sigma_ln);
  m["param.truncation_sigma"] = fmt_double(p.truncation_sigma);
  m["param.contact_eta"] = fmt_double(p.contact_eta);
  m["param.growth_envelope"] = fmt_double(p.growth_envelope);
  m["param.attraction_range"] = fmt_double(p.attraction_range);
  m["param.gap_envelope"] = fmt_double(p.gap_envelope);
  m["param.gap_trigger"] = fmt_double(p.gap_trigger);
  m["param.attraction_shell"] = fmt_double(p.attraction_shell);
  m["param.attraction_reach"] = fmt_double(p.attraction_reach);
  m["param.attraction_force"] = fmt_double(p.attraction_force);
  m["param.removal_hold_force"] = fmt_double(p.removal_hold_force);
  m["param.step3_dt"] = fmt_double(p.step3_dt);
  m["param.step3_damping"] = fmt_double(p.step3_damping);
  m["param.growth_relax_budget"] = std::to_string(p.growth_relax_budget);
  m["param.min_growth_increment"] = fmt_double(p.min_growth_increment);
  m["param.max_iterations"] = std::to_string(p.max_iterations);
  m["param.tolerances"] = fmt_double(p.density_tolerance) + "," + fmt_double(p.z_tolerance) + "," +
                          fmt_double(p.max_overlap_fraction);
  m["seed"] = std::to_string(p.seed);
  m["threads"] = std::to_string(p.threads);
  m["density"] = fmt_double(c.density());
  m["mean_z"] = fmt_double(st.mean_z);
  std::string hist;
  for (std::size_t k = 0; k < st.histogram.size(); ++k) hist += (k ? "," : "") + std::to_string(st.histogram[k]);
  m["z_histogram"] = hist;
  m["max_overlap_fraction"] = fmt_double(st.max_overlap_fraction);
  double sl = 0, sl2 = 0, sr = 0, sr3 = 0;
  for (double r : c.radius_m) {
    sl += std::log(r);
    sl2 += std::log(r) * std::log(r);
    sr += r;
    sr3 += r * r * r;
  }
  const double n = static_cast<double>(c.size());
  m["size.mean_ln_r"] = fmt_double(sl / n);
  m["size.sd_ln_r"] = fmt_double(std::sqrt(std::max(0.0, sl2 / n - (sl / n) * (sl / n))));
  m["size.mean_r_m"] = fmt_double(sr / n);
  m["size.r3_mean_cbrt_m"] = fmt_double(std::cbrt(sr3 / n));
  m["growth.final_scale"] = fmt_double(g.scale);
  m["growth.inflated_to"] = fmt_double(g.inflated_to);  // 0: no soft inflation (step 2b)
  m["attraction.extended_at"] = std::to_string(g.extended_at);  // -1: no extended attraction
  m["iterations.growth"] = std::to_string(g.grow_iters);
  m["iterations.inflation"] = std::to_string(g.inflation_iters);  // step 2b's share of iterations.growth
  m["iterations.attraction"] = std::to_string(g.it);
  m["iterations.removal"] = std::to_string(g.removal_iters);
  m["removal_trials"] = std::to_string(g.trials);
  m["neighbour_list.builds"] = std::to_string(g.nl.builds);  // steps 2 and 3 (the removal's own lists not counted)
  m["neighbour_list.refreshes"] = std::to_string(g.nl.refreshes);
  m["time_s.total"] = fmt_double(seconds_since(g.t_start));
  m["time_s.placement"] = fmt_double(g.t1);
  m["time_s.growth"] = fmt_double(g.t2 - g.t1);  // with the soft inflation and its overlap removal
  m["time_s.inflation"] = fmt_double(g.t_inflation);  // step 2b's share of time_s.growth, without its overlap removal
  const double t_removal_attraction = g.t_removal - g.t_removal_growth;
  m["time_s.attraction"] = fmt_double(g.t3 - g.t2 - t_removal_attraction);
  m["time_s.removal"] = fmt_double(t_removal_attraction);
}

}  // namespace

Configuration generate_packing(const PackingParams& p, const std::function<void(const PackingProgress&)>& progress) {
  validate_packing_params(p);
  Generation g(p, progress);
  set_up_system(g);
  place(g);
  grow(g);
  inflate(g);
  attract(g);
  CoordinationStats st;
  Configuration c = checked_result(g, st);
  write_metadata(g, st, c);
  g.report(4, g.it, st.mean_z, st.max_overlap_fraction);
  return c;
}

}  // namespace sinter
