// The first quasi-static solve of a packing with each preconditioner: iterations, times, and for
// the sparse Cholesky its analysis, factorisation, fill and memory. Prints one line per method.
//   precond_probe PACKING.sinp [tolerance=1e-4] [threads=1] [methods=bj,chol,amg]
// amg variants by environment: AMG_SMOOTH=0|1, AMG_SWEEPS, AMG_COARSE, AMG_THETA.
// PROBE_DRAG, PROBE_ROT: quasi_static.background_drag and .rotational_drag (default: the solver's).
// cluster_jacobi (method cbj) by environment: CBJ_Z (default 2), CBJ_CAP (default 8).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <numeric>

#include <Eigen/Dense>
#include <Eigen/IterativeLinearSolvers>

#include "aggregation_preconditioner.hpp"
#include "sinter/cholesky_preconditioner.hpp"
#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/params.hpp"
#include "probe_system.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

using namespace sinter;
using bench::seconds_since;
using clk = bench::Clock;

// Eigen's incomplete Cholesky (Lin-More, fill p per column, diagonal scaling, shift on failure)
// of the particle block, as a ParticlePreconditioner.
struct IncompleteCholeskyPc : ParticlePreconditioner {
  Eigen::IncompleteCholesky<double, Eigen::Lower, Eigen::NaturalOrdering<int>> ic;
  long n = 0;
  bool ok = false;
  mutable Eigen::VectorXd rhs, sol;
  bool ready() const override { return ok; }
  long dofs() const override { return n; }
  void solve(const double* r, double* z) const override {
    rhs = Eigen::Map<const Eigen::VectorXd>(r, n);
    sol = ic.solve(rhs);
    Eigen::Map<Eigen::VectorXd>(z, n) = sol;
  }
};

// Block-Jacobi over clusters: particles joined along contacts where either end has Z <= zmax
// (up to `cap` particles per cluster); each cluster's diagonal block of K inverted exactly
// (dense Cholesky), the other particles keep their 6x6 blocks. Targets the floppy modes of
// low-coordination groups (dimers, trimers hanging off the network: benchmarks 13).
struct ClusterJacobiPc : ParticlePreconditioner {
  long n = 0;
  std::vector<std::vector<int>> clusters;  // particle indices, ascending
  std::vector<Eigen::LLT<Eigen::MatrixXd>> blocks;
  long largest = 0, joined = 0;
  bool ready() const override { return n > 0; }
  long dofs() const override { return n; }
  void setup(const Eigen::SparseMatrix<double>& K_lower, const std::vector<ContactGeometry>& contacts,
             const std::vector<int>& z, int zmax, int cap) {
    const int np = static_cast<int>(z.size());
    n = 6L * np;
    std::vector<int> root(np), size(np, 1);
    std::iota(root.begin(), root.end(), 0);
    auto find = [&](int a) { while (root[a] != a) a = root[a] = root[root[a]]; return a; };
    for (const auto& g : contacts) {
      if (std::min(z[g.i], z[g.j]) > zmax) continue;
      int a = find(g.i), b = find(g.j);
      if (a == b || size[a] + size[b] > cap) continue;
      if (size[a] < size[b]) std::swap(a, b);
      root[b] = a, size[a] += size[b];
    }
    std::vector<int> id(np, -1);
    for (int i = 0; i < np; ++i) {
      const int r = find(i);
      if (id[r] < 0) id[r] = static_cast<int>(clusters.size()), clusters.emplace_back();
      clusters[id[r]].push_back(i);
    }
    const Eigen::SparseMatrix<double> K = K_lower.selfadjointView<Eigen::Lower>();
    std::vector<int> local(np, -1);
    for (const auto& c : clusters) {
      largest = std::max<long>(largest, c.size());
      if (c.size() > 1) joined += c.size();
      for (std::size_t k = 0; k < c.size(); ++k) local[c[k]] = static_cast<int>(k);
      Eigen::MatrixXd B = Eigen::MatrixXd::Zero(6 * c.size(), 6 * c.size());
      for (std::size_t k = 0; k < c.size(); ++k)
        for (int a = 0; a < 6; ++a)
          for (Eigen::SparseMatrix<double>::InnerIterator it(K, 6 * c[k] + a); it; ++it) {
            const int other = static_cast<int>(it.row() / 6);
            if (local[other] < 0 || find(other) != find(c[0])) continue;
            B(6 * local[other] + it.row() % 6, 6 * k + a) = it.value();
          }
      blocks.emplace_back(B);
      for (int i : c) local[i] = -1;
    }
  }
  void solve(const double* r, double* z) const override {
    for (std::size_t c = 0; c < clusters.size(); ++c) {
      const auto& members = clusters[c];
      rc.resize(6 * members.size());  // no allocation once the largest cluster was seen
      for (std::size_t k = 0; k < members.size(); ++k)
        rc.segment<6>(6 * k) = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(r + 6 * members[k]);
      blocks[c].solveInPlace(rc);
      for (std::size_t k = 0; k < members.size(); ++k)
        Eigen::Map<Eigen::Matrix<double, 6, 1>>(z + 6 * members[k]) = rc.segment<6>(6 * k);
    }
  }
  mutable Eigen::VectorXd rc;  // scratch of solve
};

int main(int argc, char** argv) {
  if (argc < 2) return std::fprintf(stderr, "usage: precond_probe PACKING [tol] [threads] [methods]\n"), 2;
  const Configuration c = read_configuration(argv[1]);
  const double tol = argc > 2 ? std::atof(argv[2]) : 1e-4;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 1;
  const std::string methods = argc > 4 ? argv[4] : "bj,chol";
  SimulationParams p;
  if (const char* e = std::getenv("PROBE_DRAG")) p.quasi_static.background_drag = std::atof(e);
  if (const char* e = std::getenv("PROBE_ROT")) p.quasi_static.rotational_drag = std::atof(e);
  bench::ProbeSystem ps;
  bench::assemble_probe(c, p, p.temperature.start_K, threads, ps);
  const std::vector<ContactGeometry>& contacts = ps.contacts;
  const std::vector<int>& z = ps.z;
  const double mean_z = ps.mean_z;
  QuasiStaticSystem& sys = ps.sys;
  std::printf("packing %s N %zu Z %.3f contacts %zu tol %g threads %d\n", argv[1], c.size(), mean_z,
              contacts.size(), tol, threads);
  Eigen::VectorXd ref;
  if (methods.find("bj") != std::string::npos) {
    Eigen::VectorXd q;
    const auto t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000);
    std::printf("block_jacobi iterations %d residual %.2e solve_s %.3f\n", r.iterations, r.residual, seconds_since(t0));
    ref = q;
  }
  if (methods.find("amg") != std::string::npos) {
    AggregationOptions o;
    if (const char* e = std::getenv("AMG_SMOOTH")) o.smooth_prolongator = std::atoi(e) != 0;
    if (const char* e = std::getenv("AMG_SWEEPS")) o.smoothing_sweeps = std::atoi(e);
    if (const char* e = std::getenv("AMG_COARSE")) o.coarse_dofs = std::atol(e);
    if (const char* e = std::getenv("AMG_THETA")) o.coarse_strength = std::atof(e);
    if (const char* e = std::getenv("AMG_AGGSMOOTH")) o.aggregate_smoother = std::atoi(e) != 0;
    if (const char* e = std::getenv("AMG_MERGES")) o.group_merges = std::atoi(e);
    AggregationPreconditioner amg(o);
    const bool ok = amg.setup(sys);
    const AggregationStats& s = amg.stats();
    std::string dofs;
    for (long d : s.level_dofs) dofs += std::to_string(d) + " ";
    Eigen::VectorXd q;
    const auto t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &amg);
    const double sol_s = seconds_since(t0);
    std::printf("amg ok %d smooth %d sweeps %d theta %g levels [ %s] complexity %.2f setup_s %.3f iterations %d "
                "residual %.2e solve_s %.3f\n",
                ok, o.smooth_prolongator, o.smoothing_sweeps, o.coarse_strength, dofs.c_str(),
                s.operator_complexity, s.setup_s, r.iterations, r.residual, sol_s);
    if (ref.size()) std::printf("max |q_amg - q_bj| / max |q_bj| = %.2e\n", bench::relative_difference(q, ref));
  }
  if (methods.find("dilu") != std::string::npos) {
    auto t0 = clk::now();
    sys.assemble_preconditioner(Preconditioner::incomplete_cholesky);
    const double setup_s = seconds_since(t0);
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000);
    std::printf("block_incomplete ranges of %d fallback_rows %ld setup_s %.3f iterations %d residual %.2e solve_s %.3f\n",
                sys.ic_range, sys.ic_fallback_rows, setup_s, r.iterations, r.residual, seconds_since(t0));
    if (ref.size()) std::printf("max |q_ic - q_bj| / max |q_bj| = %.2e\n", bench::relative_difference(q, ref));
    sys.assemble_preconditioner(Preconditioner::block_jacobi);
  }
  if (methods.find("eic") != std::string::npos) {
    IncompleteCholeskyPc pc;
    Eigen::SparseMatrix<double> K;
    auto t0 = clk::now();
    sys.particle_block(K);
    std::printf("particle_block_s %.3f\n", seconds_since(t0));
    pc.n = K.rows();
    if (const char* e = std::getenv("IC_SHIFT")) pc.ic.setInitialShift(std::atof(e));
    pc.ic.compute(K);
    pc.ok = pc.ic.info() == Eigen::Success;
    const double setup_s = seconds_since(t0);
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &pc);
    std::printf("incomplete_cholesky ok %d setup_s %.3f iterations %d residual %.2e solve_s %.3f\n", pc.ok,
                setup_s, r.iterations, r.residual, seconds_since(t0));
  }
  if (methods.find("cbj") != std::string::npos) {
    const int zmax = std::getenv("CBJ_Z") ? std::atoi(std::getenv("CBJ_Z")) : 2;
    const int cap = std::getenv("CBJ_CAP") ? std::atoi(std::getenv("CBJ_CAP")) : 8;
    ClusterJacobiPc pc;
    Eigen::SparseMatrix<double> K;
    auto t0 = clk::now();
    sys.particle_block(K);
    pc.setup(K, contacts, z, zmax, cap);
    const double setup_s = seconds_since(t0);
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &pc);
    std::printf("cluster_jacobi zmax %d cap %d clusters %zu joined %ld largest %ld setup_s %.3f iterations %d "
                "residual %.2e solve_s %.3f\n", zmax, cap, pc.clusters.size(), pc.joined, pc.largest, setup_s,
                r.iterations, r.residual, seconds_since(t0));
  }
  if (methods.find("chol") != std::string::npos) {
    CholeskyPreconditioner chol;
    auto t0 = clk::now();
    Eigen::SparseMatrix<double> K;
    sys.particle_block(K);
    const double build_s = seconds_since(t0);
    const bool ok = chol.factorize(sys);  // its stats time the analysis and the factorisation
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &chol);
    const double sol_s = seconds_since(t0);
    const CholeskyStats& s = chol.stats();
    std::printf("cholesky ok %d block_nnz %ld build_s %.3f analyze_s %.3f factor_s %.3f L_nnz %.3g "
                "L_MB %.0f gflop %.2f iterations %d residual %.2e solve_s %.3f\n",
                ok, static_cast<long>(K.nonZeros()), build_s, s.analyze_s, s.factor_s, s.factor_nnz,
                s.factor_nnz * 8 / 1e6, s.factor_flops / 1e9, r.iterations, r.residual, sol_s);
    if (ref.size()) std::printf("max |q_chol - q_bj| / max |q_bj| = %.2e\n", bench::relative_difference(q, ref));
  }
}
