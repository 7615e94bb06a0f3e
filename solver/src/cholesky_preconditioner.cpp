#include "sinter/cholesky_preconditioner.hpp"

#include <chrono>

#include <Eigen/CholmodSupport>

#include "sinter/quasi_static.hpp"

// OpenBLAS's thread count, when the BLAS is OpenBLAS (weak: absent elsewhere). Set to the run's
// so that two runs on two cores do not each start a thread per core.
extern "C" void openblas_set_num_threads(int) __attribute__((weak));

namespace sinter {

struct CholeskyPreconditioner::Impl {
  Eigen::SparseMatrix<double> K;  // lower triangle of the particle block
  Eigen::CholmodSupernodalLLT<Eigen::SparseMatrix<double>, Eigen::Lower> llt;
  std::vector<int> outer, inner;  // pattern of the last analysis
  mutable Eigen::VectorXd rhs, sol;
};

CholeskyPreconditioner::CholeskyPreconditioner() : impl_(std::make_unique<Impl>()) {}
CholeskyPreconditioner::~CholeskyPreconditioner() = default;
CholeskyPreconditioner::CholeskyPreconditioner(CholeskyPreconditioner&&) noexcept = default;
CholeskyPreconditioner& CholeskyPreconditioner::operator=(CholeskyPreconditioner&&) noexcept = default;

bool CholeskyPreconditioner::factorize(const QuasiStaticSystem& sys) {
  using clock = std::chrono::steady_clock;
  Impl& m = *impl_;
  if (openblas_set_num_threads) openblas_set_num_threads(sys.threads);
  sys.particle_block(m.K);
  dofs_ = m.K.rows();
  const int* op = m.K.outerIndexPtr();
  const int* ip = m.K.innerIndexPtr();
  const bool same = m.outer.size() == static_cast<std::size_t>(m.K.outerSize() + 1) &&
                    std::equal(m.outer.begin(), m.outer.end(), op) &&
                    m.inner.size() == static_cast<std::size_t>(m.K.nonZeros()) &&
                    std::equal(m.inner.begin(), m.inner.end(), ip);
  if (!same) {
    const auto t0 = clock::now();
    m.llt.analyzePattern(m.K);
    stats_.analyze_s += std::chrono::duration<double>(clock::now() - t0).count();
    ++stats_.analyses;
    stats_.factor_nnz = m.llt.cholmod().lnz;
    stats_.factor_flops = m.llt.cholmod().fl;
    m.outer.assign(op, op + m.K.outerSize() + 1);
    m.inner.assign(ip, ip + m.K.nonZeros());
  }
  const auto t0 = clock::now();
  m.llt.factorize(m.K);
  stats_.factor_s += std::chrono::duration<double>(clock::now() - t0).count();
  ++stats_.factorizations;
  ready_ = m.llt.info() == Eigen::Success;
  if (!ready_) m.outer.clear();  // analyse afresh next time
  return ready_;
}

void CholeskyPreconditioner::solve(const double* r, double* z) const {
  Impl& m = *impl_;
  m.rhs = Eigen::Map<const Eigen::VectorXd>(r, dofs_);
  m.sol = m.llt.solve(m.rhs);
  Eigen::Map<Eigen::VectorXd>(z, dofs_) = m.sol;
}

}  // namespace sinter
