// The first quasi-static solve of a packing with hypre's BoomerAMG (one V-cycle per CG iteration,
// on the particle block; the box keeps its diagonal) against block-Jacobi: iterations, setup and
// solve times, hierarchy. Issue 11 names BoomerAMG with its nodal options as a candidate; this
// probe measures it (docs/benchmarks.md section 26). Serial hypre (one MPI rank).
//   boomer_probe PACKING.sinp [tolerance=1e-3] [variants=plain,nodal,gm]
// Variants:
//   plain  scalar AMG on the 6N unknowns (classical strength, HMIS, ext+i interpolation)
//   nodal  unknown-based systems AMG (6 functions per particle, nodal strength by block norms)
//   gm     nodal plus the six rigid-body modes of each particle as interpolation vectors (the
//          elasticity setting of hypre's manual: InterpVecVariant 2)
// Environment: BAMG_THETA (strength threshold, default 0.5), BAMG_AGG (aggressive coarsening
// levels, default 0), BAMG_RELAX (relax type, default 8: l1 symmetric Gauss-Seidel).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <mpi.h>
#include <HYPRE.h>
#include <HYPRE_IJ_mv.h>
#include <HYPRE_parcsr_ls.h>

#include <Eigen/SparseCore>

#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/params.hpp"
#include "sinter/particle_preconditioner.hpp"
#include "probe_system.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

using namespace sinter;
using bench::seconds_since;
using clk = bench::Clock;
static double env_or(const char* name, double fallback) {
  const char* e = std::getenv(name);
  return e ? std::atof(e) : fallback;
}

struct BoomerPc : ParticlePreconditioner {
  long n = 0;
  bool ok = false;
  HYPRE_IJMatrix A = nullptr;
  HYPRE_ParCSRMatrix parA = nullptr;
  HYPRE_IJVector b = nullptr, x = nullptr;
  HYPRE_ParVector parb = nullptr, parx = nullptr;
  HYPRE_Solver amg = nullptr;
  std::vector<HYPRE_IJVector> modes;
  std::vector<HYPRE_ParVector> par_modes;
  std::vector<HYPRE_BigInt> idx;
  std::vector<double> zeros;  // the V-cycle's initial guess
  double setup_s = 0;

  bool ready() const override { return ok; }
  long dofs() const override { return n; }
  void solve(const double* r, double* z) const override {
    HYPRE_IJVectorSetValues(b, static_cast<HYPRE_Int>(n), idx.data(), r);
    HYPRE_IJVectorSetValues(x, static_cast<HYPRE_Int>(n), idx.data(), zeros.data());
    HYPRE_BoomerAMGSolve(amg, parA, parb, parx);
    HYPRE_IJVectorGetValues(x, static_cast<HYPRE_Int>(n), idx.data(), z);
  }

  // K: the particle block, lower triangle (column-major). positions: for the rigid-body modes.
  void setup(const Eigen::SparseMatrix<double>& K_lower, const std::vector<Vec3>& pos,
             const std::string& variant) {
    const auto t0 = clk::now();
    n = K_lower.rows();
    idx.resize(n);
    for (long i = 0; i < n; ++i) idx[i] = i;
    zeros.assign(n, 0.0);
    const Eigen::SparseMatrix<double, Eigen::RowMajor> K = K_lower.selfadjointView<Eigen::Lower>();
    HYPRE_IJMatrixCreate(MPI_COMM_WORLD, 0, n - 1, 0, n - 1, &A);
    HYPRE_IJMatrixSetObjectType(A, HYPRE_PARCSR);
    std::vector<HYPRE_Int> row_nnz(n);
    for (long i = 0; i < n; ++i) row_nnz[i] = K.outerIndexPtr()[i + 1] - K.outerIndexPtr()[i];
    HYPRE_IJMatrixSetRowSizes(A, row_nnz.data());
    HYPRE_IJMatrixInitialize(A);
    std::vector<HYPRE_BigInt> cols(K.nonZeros());
    for (long k = 0; k < K.nonZeros(); ++k) cols[k] = K.innerIndexPtr()[k];
    HYPRE_IJMatrixSetValues(A, static_cast<HYPRE_Int>(n), row_nnz.data(), idx.data(), cols.data(),
                            K.valuePtr());
    HYPRE_IJMatrixAssemble(A);
    HYPRE_IJMatrixGetObject(A, reinterpret_cast<void**>(&parA));
    for (HYPRE_IJVector* v : {&b, &x}) {
      HYPRE_IJVectorCreate(MPI_COMM_WORLD, 0, n - 1, v);
      HYPRE_IJVectorSetObjectType(*v, HYPRE_PARCSR);
      HYPRE_IJVectorInitialize(*v);
      HYPRE_IJVectorAssemble(*v);
    }
    HYPRE_IJVectorGetObject(b, reinterpret_cast<void**>(&parb));
    HYPRE_IJVectorGetObject(x, reinterpret_cast<void**>(&parx));

    HYPRE_BoomerAMGCreate(&amg);
    HYPRE_BoomerAMGSetMaxIter(amg, 1);  // one V-cycle: a preconditioner
    HYPRE_BoomerAMGSetTol(amg, 0.0);
    HYPRE_BoomerAMGSetPrintLevel(amg, 1);  // the hierarchy's table, at setup
    HYPRE_BoomerAMGSetStrongThreshold(amg, env_or("BAMG_THETA", 0.5));
    HYPRE_BoomerAMGSetCoarsenType(amg, 10);  // HMIS
    HYPRE_BoomerAMGSetInterpType(amg, 6);    // extended+i
    HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
    HYPRE_BoomerAMGSetAggNumLevels(amg, static_cast<int>(env_or("BAMG_AGG", 0)));
    HYPRE_BoomerAMGSetRelaxType(amg, static_cast<int>(env_or("BAMG_RELAX", 8)));  // symmetric: CG needs it
    HYPRE_BoomerAMGSetRelaxOrder(amg, 0);
    HYPRE_BoomerAMGSetCycleRelaxType(amg, 9, 3);  // coarsest: Gaussian elimination
    HYPRE_BoomerAMGSetNumSweeps(amg, 1);
    if (variant == "nodal" || variant == "gm") {
      HYPRE_BoomerAMGSetNumFunctions(amg, 6);
      HYPRE_BoomerAMGSetNodal(amg, 4);  // row-sum norm of each 6x6 block
      HYPRE_BoomerAMGSetNodalDiag(amg, 1);
    }
    if (variant == "gm") {
      // Rigid-body modes: translation e_k, and rotation about axis e_k: u = e_k x p, omega = e_k.
      const long np = n / 6;
      for (int k = 0; k < 6; ++k) {
        std::vector<double> m(n, 0.0);
        for (long i = 0; i < np; ++i) {
          if (k < 3) {
            m[6 * i + k] = 1;
          } else {
            Vec3 e = Vec3::Zero();
            e[k - 3] = 1;
            const Vec3 u = e.cross(pos[i]);
            for (int d = 0; d < 3; ++d) m[6 * i + d] = u[d], m[6 * i + 3 + d] = e[d];
          }
        }
        HYPRE_IJVector v;
        HYPRE_IJVectorCreate(MPI_COMM_WORLD, 0, n - 1, &v);
        HYPRE_IJVectorSetObjectType(v, HYPRE_PARCSR);
        HYPRE_IJVectorInitialize(v);
        HYPRE_IJVectorSetValues(v, static_cast<HYPRE_Int>(n), idx.data(), m.data());
        HYPRE_IJVectorAssemble(v);
        HYPRE_ParVector pv;
        HYPRE_IJVectorGetObject(v, reinterpret_cast<void**>(&pv));
        modes.push_back(v);
        par_modes.push_back(pv);
      }
      HYPRE_BoomerAMGSetInterpVecVariant(amg, 2);
      HYPRE_BoomerAMGSetInterpVecQMax(amg, 4);
      HYPRE_BoomerAMGSetInterpVectors(amg, 6, par_modes.data());
    }
    ok = HYPRE_BoomerAMGSetup(amg, parA, parb, parx) == 0;
    setup_s = seconds_since(t0);
  }
  ~BoomerPc() override {
    if (amg) HYPRE_BoomerAMGDestroy(amg);
    for (auto v : modes) HYPRE_IJVectorDestroy(v);
    if (A) HYPRE_IJMatrixDestroy(A);
    if (b) HYPRE_IJVectorDestroy(b);
    if (x) HYPRE_IJVectorDestroy(x);
  }
};

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  if (argc < 2) return std::fprintf(stderr, "usage: boomer_probe PACKING [tol] [variants]\n"), 2;
  HYPRE_Init();
  const Configuration c = read_configuration(argv[1]);
  const double tol = argc > 2 ? std::atof(argv[2]) : 1e-3;
  const std::string variants = argc > 3 ? argv[3] : "plain,nodal,gm";
  const SimulationParams p;
  bench::ProbeSystem ps;
  bench::assemble_probe(c, p, p.temperature.start_K, 1, ps);
  const std::vector<ContactGeometry>& contacts = ps.contacts;
  const double mean_z = ps.mean_z;
  const QuasiStaticSystem& sys = ps.sys;
  std::printf("packing %s N %zu Z %.3f contacts %zu tol %g\n", argv[1], c.size(), mean_z, contacts.size(), tol);
  Eigen::VectorXd ref;
  {
    Eigen::VectorXd q;
    const auto t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000);
    std::printf("block_jacobi iterations %d residual %.2e solve_s %.3f\n", r.iterations, r.residual, seconds_since(t0));
    ref = q;
  }
  Eigen::SparseMatrix<double> K;
  sys.particle_block(K);
  std::stringstream ss(variants);
  for (std::string v; std::getline(ss, v, ',');) {
    BoomerPc pc;
    pc.setup(K, c.position_m, v);
    Eigen::VectorXd q;
    const auto t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 5000, &pc);
    const double sol_s = seconds_since(t0);
    std::printf("boomeramg %s ok %d theta %g setup_s %.3f iterations %d converged %d residual %.2e "
                "solve_s %.3f max|q-q_bj|/max|q_bj| %.2e\n",
                v.c_str(), pc.ok, env_or("BAMG_THETA", 0.5), pc.setup_s, r.iterations,
                r.converged, r.residual, sol_s, bench::relative_difference(q, ref));
    std::fflush(stdout);
  }
  HYPRE_Finalize();
  MPI_Finalize();
}
