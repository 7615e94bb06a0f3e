#pragma once
// The particle block of the quasi-static system factorised by a supernodal sparse Cholesky
// (CHOLMOD, through Eigen's CholmodSupport), used as the CG preconditioner over many steps: the
// box unknown gets its diagonal, so with a fresh factor the preconditioned operator is the
// identity plus a rank-two term (CG converges in a few iterations). An older factor stays a good
// preconditioner while the contact network changes slowly; the caller refactorises when the
// iteration count grows. The symbolic analysis is kept while the matrix pattern is unchanged.
#include <Eigen/SparseCore>
#include <memory>
#include <vector>

#include "sinter/particle_preconditioner.hpp"

namespace sinter {

class QuasiStaticSystem;

struct CholeskyStats {
  long analyses = 0, factorizations = 0;
  double analyze_s = 0, factor_s = 0;   // cumulative wall time
  double factor_nnz = 0;                // nonzeros of L at the last analysis
  double factor_flops = 0;              // flops of one numeric factorisation (CHOLMOD's count)
};

class CholeskyPreconditioner : public ParticlePreconditioner {
 public:
  CholeskyPreconditioner();
  ~CholeskyPreconditioner() override;
  CholeskyPreconditioner(CholeskyPreconditioner&&) noexcept;
  CholeskyPreconditioner& operator=(CholeskyPreconditioner&&) noexcept;

  // Factorises the particle block of sys (analysing first when its pattern changed). Returns
  // false if the factorisation failed (not positive definite to CHOLMOD).
  bool factorize(const QuasiStaticSystem& sys);
  bool ready() const override { return ready_; }
  long dofs() const override { return dofs_; }
  void solve(const double* r, double* z) const override;
  void reset() { ready_ = false; }
  const CholeskyStats& stats() const { return stats_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  bool ready_ = false;
  long dofs_ = 0;
  CholeskyStats stats_;
};

}  // namespace sinter
