#pragma once
// Smoothed aggregation multigrid (Vanek, Mandel and Brezina 1996) on the particle block of the
// quasi-static system, applied as one symmetric V-cycle per CG iteration. Why it fits: the slow
// modes of block-Jacobi CG are collective motions of groups of particles that barely stretch
// their contacts; the rigid-body motions (3 translations, 3 rotations) of a group are exactly
// such motions, so they form the coarse space. Level 0 aggregates are grown on the contact graph
// (a particle with its contact partners), their rigid-body modes placed by the contacts' branch
// vectors (periodic images need no unwrapping); coarser levels aggregate by the coarse matrix's
// block graph and carry the modes through the QR factors. The prolongators are smoothed by one
// damped block-Jacobi step, the smoother is damped block-Jacobi, the coarsest level a sparse
// Cholesky (CHOLMOD).
// A prototype, measured and set aside (docs/benchmarks.md section 13): at Z0 = 6 it cuts the CG
// iterations tenfold, at Z0 = 4 threefold only, because the soft modes of a near-isostatic
// network are not locally rigid; per V-cycle and in setup it costs more than it saves.
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "sinter/particle_preconditioner.hpp"

namespace sinter {

class QuasiStaticSystem;

struct AggregationOptions {
  bool smooth_prolongator = true;
  int smoothing_sweeps = 1;       // pre- and post-smoothing steps per level
  bool aggregate_smoother = true; // level 0 smoothed by block-Jacobi over its aggregates
  int group_merges = 0;           // ... merged this many times more over their contact graph
  long coarse_dofs = 3000;        // stop coarsening at or below this size
  int max_levels = 8;
  double coarse_strength = 0.0;   // block strength threshold on levels >= 1 (0: every block)
};

struct AggregationStats {
  long setups = 0;
  double setup_s = 0;                  // cumulative wall time
  std::vector<long> level_dofs;        // of the last setup
  double operator_complexity = 0;      // sum of nnz(A_l) / nnz(A_0), last setup
};

class AggregationPreconditioner : public ParticlePreconditioner {
 public:
  explicit AggregationPreconditioner(AggregationOptions o = {});
  ~AggregationPreconditioner() override;
  AggregationPreconditioner(AggregationPreconditioner&&) noexcept;
  AggregationPreconditioner& operator=(AggregationPreconditioner&&) noexcept;

  // Builds the hierarchy for the current particle block of sys. False if the coarsest matrix
  // could not be factorised.
  bool setup(const QuasiStaticSystem& sys);
  bool ready() const override { return ready_; }
  long dofs() const override { return dofs_; }
  void solve(const double* r, double* z) const override;
  void reset() { ready_ = false; }
  const AggregationStats& stats() const { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  AggregationOptions opt_;
  bool ready_ = false;
  long dofs_ = 0;
  AggregationStats stats_;
};

}  // namespace sinter
