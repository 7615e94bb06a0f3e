// The first quasi-static solve of a packing with each preconditioner: iterations, times, and for
// the sparse Cholesky its analysis, factorisation, fill and memory. Prints one line per method.
//   precond_probe PACKING.sinp [tolerance=1e-4] [threads=1] [methods=bj,chol,amg]
// amg variants by environment: AMG_SMOOTH=0|1, AMG_SWEEPS, AMG_COARSE, AMG_THETA.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <Eigen/IterativeLinearSolvers>

#include "aggregation_preconditioner.hpp"
#include "sinter/cholesky_preconditioner.hpp"
#include "sinter/configuration.hpp"
#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/params.hpp"
#include "sinter/quasi_static.hpp"
#include "sinter/tables.hpp"

using namespace sinter;
using clk = std::chrono::steady_clock;
static double since(clk::time_point t) { return std::chrono::duration<double>(clk::now() - t).count(); }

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

int main(int argc, char** argv) {
  if (argc < 2) return std::fprintf(stderr, "usage: precond_probe PACKING [tol] [threads] [methods]\n"), 2;
  const Configuration c = read_configuration(argv[1]);
  const double tol = argc > 2 ? std::atof(argv[2]) : 1e-4;
  const int threads = argc > 3 ? std::atoi(argv[3]) : 1;
  const std::string methods = argc > 4 ? argv[4] : "bj,chol";
  const SimulationParams p;
  NeighborList nl;
  double rmax = 0;
  for (double r : c.radius_m) rmax = std::max(rmax, r);
  nl.build(c.position_m, c.radius_m, c.box_m, p.model.contact_eta, 0.05 * rmax, threads);
  std::vector<ContactGeometry> contacts;
  nl.find_contacts(c.position_m, c.radius_m, c.box_m, contacts, threads);
  std::vector<int> z(c.size(), 0);
  for (const auto& g : contacts) ++z[g.i], ++z[g.j];
  const double mean_z = 2.0 * contacts.size() / c.size();
  const ContactLaw law = ContactLaw::at(p.material, p.model, shipped_equilibrium_surfaces(),
                                        p.temperature.start_K, mean_z);
  QuasiStaticSystem sys;
  sys.assemble(contacts, c.radius_m, z, law, std::pow(c.box_m, 3), 0, p.quasi_static.background_drag,
               Preconditioner::block_jacobi, threads);
  std::printf("packing %s N %zu Z %.3f contacts %zu tol %g threads %d\n", argv[1], c.size(), mean_z,
              contacts.size(), tol, threads);
  Eigen::VectorXd ref;
  if (methods.find("bj") != std::string::npos) {
    Eigen::VectorXd q;
    const auto t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000);
    std::printf("block_jacobi iterations %d residual %.2e solve_s %.3f\n", r.iterations, r.residual, since(t0));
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
    const double sol_s = since(t0);
    std::printf("amg ok %d smooth %d sweeps %d theta %g levels [ %s] complexity %.2f setup_s %.3f iterations %d "
                "residual %.2e solve_s %.3f\n",
                ok, o.smooth_prolongator, o.smoothing_sweeps, o.coarse_strength, dofs.c_str(),
                s.operator_complexity, s.setup_s, r.iterations, r.residual, sol_s);
    if (ref.size()) std::printf("max |q_amg - q_bj| / max |q_bj| = %.2e\n", (q - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff());
  }
  if (methods.find("dilu") != std::string::npos) {
    auto t0 = clk::now();
    sys.assemble_preconditioner(Preconditioner::incomplete_cholesky);
    const double setup_s = since(t0);
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000);
    std::printf("block_incomplete ranges of %d fallback_rows %ld setup_s %.3f iterations %d residual %.2e solve_s %.3f\n",
                sys.ic_range, sys.ic_fallback_rows, setup_s, r.iterations, r.residual, since(t0));
    if (ref.size()) std::printf("max |q_ic - q_bj| / max |q_bj| = %.2e\n", (q - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff());
    sys.assemble_preconditioner(Preconditioner::block_jacobi);
  }
  if (methods.find("eic") != std::string::npos) {
    IncompleteCholeskyPc pc;
    Eigen::SparseMatrix<double> K;
    auto t0 = clk::now();
    sys.particle_block(K);
    std::printf("particle_block_s %.3f\n", since(t0));
    pc.n = K.rows();
    if (const char* e = std::getenv("IC_SHIFT")) pc.ic.setInitialShift(std::atof(e));
    pc.ic.compute(K);
    pc.ok = pc.ic.info() == Eigen::Success;
    const double setup_s = since(t0);
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &pc);
    std::printf("incomplete_cholesky ok %d setup_s %.3f iterations %d residual %.2e solve_s %.3f\n", pc.ok,
                setup_s, r.iterations, r.residual, since(t0));
  }
  if (methods.find("chol") != std::string::npos) {
    CholeskyPreconditioner chol;
    auto t0 = clk::now();
    Eigen::SparseMatrix<double> K;
    sys.particle_block(K);
    const double build_s = since(t0);
    const bool ok = chol.factorize(sys);  // its stats time the analysis and the factorisation
    Eigen::VectorXd q;
    t0 = clk::now();
    const SolveReport r = solve(sys, q, tol, 100000, &chol);
    const double sol_s = since(t0);
    const CholeskyStats& s = chol.stats();
    std::printf("cholesky ok %d block_nnz %ld build_s %.3f analyze_s %.3f factor_s %.3f L_nnz %.3g "
                "L_MB %.0f gflop %.2f iterations %d residual %.2e solve_s %.3f\n",
                ok, static_cast<long>(K.nonZeros()), build_s, s.analyze_s, s.factor_s, s.factor_nnz,
                s.factor_nnz * 8 / 1e6, s.factor_flops / 1e9, r.iterations, r.residual, sol_s);
    if (ref.size()) std::printf("max |q_chol - q_bj| / max |q_bj| = %.2e\n", (q - ref).cwiseAbs().maxCoeff() / ref.cwiseAbs().maxCoeff());
  }
}
