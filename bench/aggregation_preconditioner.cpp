#include "aggregation_preconditioner.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>

#include <Eigen/CholmodSupport>
#include <Eigen/Dense>

#include "sinter/quasi_static.hpp"

namespace sinter {

namespace {
using RowMat = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Mat6 = Eigen::Matrix<double, 6, 6>;

// y = A x, rows split statically over the threads (each row summed by one thread: deterministic).
void spmv(const RowMat& A, const Eigen::VectorXd& x, Eigen::VectorXd& y, int threads) {
  y.resize(A.rows());
  const int* outer = A.outerIndexPtr();
  const int* inner = A.innerIndexPtr();
  const double* val = A.valuePtr();
  const double* xp = x.data();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long r = 0; r < A.rows(); ++r) {
    double s = 0;
    for (int k = outer[r]; k < outer[r + 1]; ++k) s += val[k] * xp[inner[k]];
    y[r] = s;
  }
}

// Undirected graph in CSR form: the neighbours of node i are adj[start[i] .. start[i+1]).
struct Graph {
  std::vector<int> start, adj;
  std::vector<double> weight;  // connection strength (larger: joined first)
  int nodes() const { return static_cast<int>(start.size()) - 1; }
};

// Greedy aggregation (Vanek et al.): (1) a node all of whose neighbours are free starts an
// aggregate with them; (2) a free node joins its strongest neighbour's aggregate of step 1;
// (3) what is left groups with its free neighbours. Every aggregate is connected in the graph.
int aggregate(const Graph& g, std::vector<int>& agg) {
  const int n = g.nodes();
  agg.assign(n, -1);
  int count = 0;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    bool free = true;
    for (int e = g.start[i]; e < g.start[i + 1] && free; ++e) free = agg[g.adj[e]] < 0;
    if (!free) continue;
    agg[i] = count;
    for (int e = g.start[i]; e < g.start[i + 1]; ++e) agg[g.adj[e]] = count;
    ++count;
  }
  const std::vector<int> first = agg;
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    int best = -1;
    for (int e = g.start[i]; e < g.start[i + 1]; ++e)
      if (first[g.adj[e]] >= 0 && (best < 0 || g.weight[e] > g.weight[best])) best = e;
    if (best >= 0) agg[i] = first[g.adj[best]];
  }
  for (int i = 0; i < n; ++i) {
    if (agg[i] >= 0) continue;
    agg[i] = count;
    for (int e = g.start[i]; e < g.start[i + 1]; ++e)
      if (agg[g.adj[e]] < 0) agg[g.adj[e]] = count;
    ++count;
  }
  return count;
}

// The contact graph of the system, with each edge's branch vector x_j - x_i.
Graph contact_graph(const QuasiStaticSystem& sys, std::vector<Vec3>& branch) {
  const auto& rows = sys.rows();
  const int n = sys.particles();
  Graph g;
  g.start.assign(n + 1, 0);
  for (const ContactRow& r : rows) ++g.start[r.i + 1], ++g.start[r.j + 1];
  for (int i = 0; i < n; ++i) g.start[i + 1] += g.start[i];
  g.adj.resize(g.start[n]);
  g.weight.resize(g.start[n]);
  branch.resize(g.start[n]);
  std::vector<int> fill(g.start.begin(), g.start.end() - 1);
  for (const ContactRow& r : rows) {
    if (r.i == r.j) continue;  // a particle touching its own image moves rigidly with itself
    const Vec3 b = r.len() * Vec3(r.nx, r.ny, r.nz);
    int e = fill[r.i]++;
    g.adj[e] = r.j, g.weight[e] = r.eta_n, branch[e] = b;
    e = fill[r.j]++;
    g.adj[e] = r.i, g.weight[e] = r.eta_n, branch[e] = -b;
  }
  // Self contacts left holes: compact.
  std::vector<int> start(n + 1, 0);
  int k = 0;
  for (int i = 0; i < n; ++i) {
    for (int e = g.start[i]; e < fill[i]; ++e) g.adj[k] = g.adj[e], g.weight[k] = g.weight[e], branch[k++] = branch[e];
    start[i + 1] = k;
  }
  g.start = std::move(start);
  g.adj.resize(k), g.weight.resize(k), branch.resize(k);
  return g;
}

// Block graph of a matrix with 6x6 blocks: J is a neighbour of I when ||A_IJ||_F exceeds
// theta sqrt(||A_II||_F ||A_JJ||_F).
Graph block_graph(const RowMat& A, double theta) {
  const int n = static_cast<int>(A.rows() / 6);
  std::vector<double> dnorm(n, 0);
  std::vector<double> acc(n, 0);
  std::vector<int> touched;
  Graph g;
  g.start.assign(n + 1, 0);
  std::vector<std::vector<std::pair<int, double>>> nb(n);
  for (int I = 0; I < n; ++I) {
    touched.clear();
    for (long r = 6L * I; r < 6L * I + 6; ++r)
      for (RowMat::InnerIterator it(A, r); it; ++it) {
        const int J = static_cast<int>(it.col() / 6);
        if (acc[J] == 0) touched.push_back(J);
        acc[J] += it.value() * it.value() + 1e-300;  // keeps a structural zero counted once
      }
    for (int J : touched) {
      if (J == I) dnorm[I] = std::sqrt(acc[J]);
      else nb[I].emplace_back(J, std::sqrt(acc[J]));
      acc[J] = 0;
    }
  }
  for (int I = 0; I < n; ++I) {
    std::sort(nb[I].begin(), nb[I].end());
    for (const auto& [J, f] : nb[I]) {
      const double s = f / std::sqrt(dnorm[I] * dnorm[J]);
      if (s > theta) g.adj.push_back(J), g.weight.push_back(s);
    }
    g.start[I + 1] = static_cast<int>(g.adj.size());
  }
  return g;
}

// Inverted 6x6 diagonal blocks (symmetric part); a block that is not positive definite gets the
// inverse of its diagonal.
std::vector<Mat6> diagonal_block_inverses(const RowMat& A) {
  const long n = A.rows() / 6;
  std::vector<Mat6> inv(n);
  for (long I = 0; I < n; ++I) {
    Mat6 B = Mat6::Zero();
    for (long r = 6 * I; r < 6 * I + 6; ++r)
      for (RowMat::InnerIterator it(A, r); it; ++it)
        if (it.col() >= 6 * I && it.col() < 6 * I + 6) B(r - 6 * I, it.col() - 6 * I) = it.value();
    B = 0.5 * (B + B.transpose()).eval();
    Eigen::LLT<Mat6> llt(B);
    if (llt.info() == Eigen::Success) inv[I] = llt.solve(Mat6::Identity());
    else inv[I] = B.diagonal().cwiseMax(1e-300).cwiseInverse().asDiagonal();
  }
  return inv;
}

RowMat block_diagonal(const std::vector<Mat6>& inv) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(36 * inv.size());
  for (long I = 0; I < static_cast<long>(inv.size()); ++I)
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) t.emplace_back(6 * I + r, 6 * I + c, inv[I](r, c));
  RowMat D(6 * inv.size(), 6 * inv.size());
  D.setFromTriplets(t.begin(), t.end());
  return D;
}

// Block-Jacobi over groups of nodes (6 unknowns each): each group's diagonal block inverted
// densely. Groups larger than one particle see the rolling and twisting mechanisms inside them,
// which no contact resists (only the drag), and which a rigid-body coarse space does not hold.
struct GroupSmoother {
  std::vector<int> start, dof;          // dofs of group g: dof[start[g] .. start[g+1])
  std::vector<Eigen::MatrixXd> inv;
  void build(const RowMat& A, const std::vector<std::vector<int>>& groups) {
    start.assign(1, 0);
    dof.clear();
    for (const auto& g : groups) {
      for (int i : g)
        for (int k = 0; k < 6; ++k) dof.push_back(6 * i + k);
      start.push_back(static_cast<int>(dof.size()));
    }
    inv.resize(groups.size());
    std::vector<int> local(A.rows(), -1);
    for (std::size_t g = 0; g < groups.size(); ++g) {
      const int s0 = start[g], m = start[g + 1] - s0;
      for (int k = 0; k < m; ++k) local[dof[s0 + k]] = k;
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(m, m);
      for (int k = 0; k < m; ++k)
        for (RowMat::InnerIterator it(A, dof[s0 + k]); it; ++it)
          if (local[it.col()] >= 0) B(k, local[it.col()]) = it.value();
      B = 0.5 * (B + B.transpose()).eval();
      Eigen::LLT<Eigen::MatrixXd> llt(B);
      if (llt.info() == Eigen::Success) inv[g] = llt.solve(Eigen::MatrixXd::Identity(m, m));
      else inv[g] = B.diagonal().cwiseMax(1e-300).cwiseInverse().asDiagonal();
      for (int k = 0; k < m; ++k) local[dof[s0 + k]] = -1;
    }
  }
  void apply(const Eigen::VectorXd& x, Eigen::VectorXd& y, double scale, int threads) const {
    y.resize(x.size());
#pragma omp parallel for num_threads(threads) schedule(static)
    for (long g = 0; g < static_cast<long>(inv.size()); ++g) {
      const int s0 = start[g], m = start[g + 1] - s0;
      Eigen::VectorXd xl(m);
      for (int k = 0; k < m; ++k) xl[k] = x[dof[s0 + k]];
      const Eigen::VectorXd yl = inv[g] * xl;
      for (int k = 0; k < m; ++k) y[dof[s0 + k]] = scale * yl[k];
    }
  }
  // Largest eigenvalue of G^-1 A, the largest Ritz value of 20 steps of G-preconditioned CG
  // (its coefficients are Lanczos's), times 1.1; a random start so local modes are seen too.
  double spectral_radius(const RowMat& A, int threads) const {
    Eigen::VectorXd b(A.rows()), x = Eigen::VectorXd::Zero(A.rows()), r, z, p, q;
    std::uint64_t h = 0x9e3779b97f4a7c15ull;
    for (long k = 0; k < b.size(); ++k) {
      h ^= h << 13, h ^= h >> 7, h ^= h << 17;
      b[k] = static_cast<double>(h >> 11) * 0x1.0p-53 - 0.5;
    }
    r = b;
    apply(r, z, 1.0, threads);
    p = z;
    double rz = r.dot(z), alpha_prev = 1, beta_prev = 0;
    std::vector<double> diag, off;
    for (int it = 0; it < 20; ++it) {
      spmv(A, p, q, threads);
      const double pq = p.dot(q);
      if (!(pq > 0) || !(rz > 0)) break;
      const double alpha = rz / pq;
      diag.push_back(1 / alpha + (it ? beta_prev / alpha_prev : 0));
      r -= alpha * q;
      apply(r, z, 1.0, threads);
      const double rz_new = r.dot(z);
      const double beta = rz_new / rz;
      off.push_back(std::sqrt(std::max(beta, 0.0)) / alpha);
      p = z + beta * p;
      rz = rz_new, alpha_prev = alpha, beta_prev = beta;
    }
    const int k = static_cast<int>(diag.size());
    if (k == 0) return 2;
    Eigen::MatrixXd T = Eigen::MatrixXd::Zero(k, k);
    for (int i = 0; i < k; ++i) {
      T(i, i) = diag[i];
      if (i + 1 < k) T(i, i + 1) = T(i + 1, i) = off[i];
    }
    return 1.1 * Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(T, Eigen::EigenvaluesOnly).eigenvalues().maxCoeff();
  }
};

}  // namespace

struct AggregationPreconditioner::Impl {
  struct Level {
    RowMat A;                 // operator of this level
    RowMat P, R;              // prolongation from the next level and its transpose
    std::vector<Mat6> dinv;   // for the prolongator's smoothing
    GroupSmoother smoother;
    double omega = 0;         // of the smoother
    mutable Eigen::VectorXd b, x, t, s;
  };
  std::vector<Level> levels;
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> coarse;
  int threads = 1;
  int sweeps = 1;

  void cycle(std::size_t l) const {
    const Level& L = levels[l];
    if (l + 1 == levels.size()) {
      L.x = coarse.solve(L.b);
      return;
    }
    const Level& C = levels[l + 1];
    L.x.setZero(L.b.size());
    for (int k = 0; k < sweeps; ++k) smooth(L);
    spmv(L.A, L.x, L.t, threads);
    L.t = L.b - L.t;
    spmv(L.R, L.t, C.b, threads);
    cycle(l + 1);
    spmv(L.P, C.x, L.t, threads);
    L.x += L.t;
    for (int k = 0; k < sweeps; ++k) smooth(L);
  }
  void smooth(const Level& L) const {
    spmv(L.A, L.x, L.t, threads);
    L.t = L.b - L.t;
    L.smoother.apply(L.t, L.s, L.omega, threads);
    L.x += L.s;
  }
};

AggregationPreconditioner::AggregationPreconditioner(AggregationOptions o)
    : impl_(std::make_unique<Impl>()), opt_(o) {}
AggregationPreconditioner::~AggregationPreconditioner() = default;
AggregationPreconditioner::AggregationPreconditioner(AggregationPreconditioner&&) noexcept = default;
AggregationPreconditioner& AggregationPreconditioner::operator=(AggregationPreconditioner&&) noexcept = default;

bool AggregationPreconditioner::setup(const QuasiStaticSystem& sys) {
  const auto t0 = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  m.threads = sys.threads;
  m.sweeps = opt_.smoothing_sweeps;
  m.levels.clear();
  stats_.level_dofs.clear();
  Eigen::SparseMatrix<double> lower;
  sys.particle_block(lower);
  dofs_ = lower.rows();
  m.levels.emplace_back();
  m.levels[0].A = RowMat(lower.selfadjointView<Eigen::Lower>());

  // Near-null space of level 0: each particle's rigid-body modes about its aggregate's root.
  std::vector<Vec3> branch;
  Graph g = contact_graph(sys, branch);
  std::vector<Mat6> nullspace;  // per node: the 6 modes restricted to its 6 unknowns
  for (int level = 0;; ++level) {
    Impl::Level& L = m.levels[level];
    const long n = L.A.rows() / 6;
    stats_.level_dofs.push_back(L.A.rows());
    if (L.A.rows() <= opt_.coarse_dofs || level + 1 >= opt_.max_levels) break;
    if (level > 0) g = block_graph(L.A, opt_.coarse_strength);
    std::vector<int> agg;
    const int na = aggregate(g, agg);
    if (na * 1.2 > n) break;  // coarsening stalled
    std::vector<std::vector<int>> members(na);
    for (int i = 0; i < n; ++i) members[agg[i]].push_back(i);
    if (level == 0) {
      // Positions relative to the aggregate's first member, by the branch vectors (breadth first).
      std::vector<Vec3> pos(n, Vec3::Zero());
      std::vector<char> seen(n, 0);
      std::vector<int> queue;
      for (int a = 0; a < na; ++a) {
        queue.assign(1, members[a][0]);
        seen[members[a][0]] = 1;
        for (std::size_t q = 0; q < queue.size(); ++q) {
          const int i = queue[q];
          for (int e = g.start[i]; e < g.start[i + 1]; ++e) {
            const int j = g.adj[e];
            if (agg[j] == a && !seen[j]) seen[j] = 1, pos[j] = pos[i] + branch[e], queue.push_back(j);
          }
        }
      }
      nullspace.resize(n);
      for (int i = 0; i < n; ++i) {
        const Vec3& x = pos[i];
        Mat6 B = Mat6::Identity();
        // rotation e_k moves the particle by e_k x x and turns it by e_k: u block = -[x]x
        B.block<3, 3>(0, 3) << 0, x.z(), -x.y(), -x.z(), 0, x.x(), x.y(), -x.x(), 0;
        nullspace[i] = B;
      }
    }
    // Tentative prolongator: the modes of each aggregate, orthonormalised (thin QR).
    std::vector<Eigen::Triplet<double>> trip;
    trip.reserve(36 * n);
    std::vector<Mat6> coarse_nullspace(na);
    for (int a = 0; a < na; ++a) {
      const auto& mem = members[a];
      Eigen::MatrixXd B(6 * mem.size(), 6);
      for (std::size_t k = 0; k < mem.size(); ++k) B.middleRows<6>(6 * k) = nullspace[mem[k]];
      Eigen::HouseholderQR<Eigen::MatrixXd> qr(B);
      const Eigen::MatrixXd Q = qr.householderQ() * Eigen::MatrixXd::Identity(B.rows(), 6);
      coarse_nullspace[a] = qr.matrixQR().topRows<6>().triangularView<Eigen::Upper>();
      for (std::size_t k = 0; k < mem.size(); ++k)
        for (int r = 0; r < 6; ++r)
          for (int c = 0; c < 6; ++c) trip.emplace_back(6 * mem[k] + r, 6 * a + c, Q(6 * k + r, c));
    }
    RowMat T(6 * n, 6L * na);
    T.setFromTriplets(trip.begin(), trip.end());
    L.dinv = diagonal_block_inverses(L.A);
    if (level == 0 && opt_.aggregate_smoother) {
      // Groups: the aggregates, merged opt_.group_merges times more over their own contact graph.
      std::vector<int> group = agg;
      int ng = na;
      for (int k = 0; k < opt_.group_merges; ++k) {
        Graph gg;
        gg.start.assign(ng + 1, 0);
        std::vector<std::vector<int>> nb(ng);
        for (int i = 0; i < n; ++i)
          for (int e = g.start[i]; e < g.start[i + 1]; ++e)
            if (group[g.adj[e]] != group[i]) nb[group[i]].push_back(group[g.adj[e]]);
        for (int a = 0; a < ng; ++a) {
          std::sort(nb[a].begin(), nb[a].end());
          nb[a].erase(std::unique(nb[a].begin(), nb[a].end()), nb[a].end());
          for (int b : nb[a]) gg.adj.push_back(b), gg.weight.push_back(1);
          gg.start[a + 1] = static_cast<int>(gg.adj.size());
        }
        std::vector<int> up;
        ng = aggregate(gg, up);
        for (int& x : group) x = up[x];
      }
      std::vector<std::vector<int>> groups(ng);
      for (int i = 0; i < n; ++i) groups[group[i]].push_back(i);
      L.smoother.build(L.A, groups);
    } else {
      std::vector<std::vector<int>> single(n);
      for (int i = 0; i < n; ++i) single[i] = {i};
      L.smoother.build(L.A, single);
    }
    // Level 0 is a sum of two-particle contact terms and the drag, so lambda_max(G^-1 A) <= 2
    // for any grouping (each term is at most twice its diagonal part); coarser levels estimate.
    const double rho = level == 0 ? 2.0 : L.smoother.spectral_radius(L.A, m.threads);
    L.omega = 4.0 / (3.0 * rho);
    if (opt_.smooth_prolongator) {
      const double omega_p = L.omega;  // the smoother's groups are single nodes above level 0
      const RowMat AT = L.A * T;
      const RowMat DAT = block_diagonal(L.dinv) * AT;
      L.P = T - omega_p * DAT;
    } else {
      L.P = std::move(T);
    }
    L.R = L.P.transpose();
    const RowMat AP = L.A * L.P;
    RowMat Ac = L.R * AP;
    m.levels.emplace_back();
    m.levels.back().A = std::move(Ac);
    nullspace = std::move(coarse_nullspace);
  }
  const RowMat& Ac = m.levels.back().A;
  const Eigen::SparseMatrix<double> coarse_lower = Eigen::SparseMatrix<double>(Ac).triangularView<Eigen::Lower>();
  m.coarse.compute(coarse_lower);
  ready_ = m.coarse.info() == Eigen::Success;
  double nnz = 0;
  for (const auto& L : m.levels) nnz += L.A.nonZeros();
  stats_.operator_complexity = nnz / m.levels[0].A.nonZeros();
  ++stats_.setups;
  stats_.setup_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return ready_;
}

void AggregationPreconditioner::solve(const double* r, double* z) const {
  const Impl& m = *impl_;
  m.levels[0].b = Eigen::Map<const Eigen::VectorXd>(r, dofs_);
  m.cycle(0);
  Eigen::Map<Eigen::VectorXd>(z, dofs_) = m.levels[0].x;
}

}  // namespace sinter
