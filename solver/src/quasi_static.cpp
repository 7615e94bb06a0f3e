#include "sinter/quasi_static.hpp"

#include <omp.h>

#include <algorithm>

#include <Eigen/Cholesky>
#include <Eigen/IterativeLinearSolvers>

namespace sinter {

namespace {
// Static contiguous ranges per thread: deterministic partial sums for a given thread count.
inline std::pair<long, long> chunk(long n, int tid, int nt) { return {n * tid / nt, n * (tid + 1) / nt}; }

inline Eigen::Matrix3d cross_matrix(const Vec3& n) {
  Eigen::Matrix3d m;
  m << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
  return m;
}
}  // namespace

void QuasiStaticSystem::assemble(const std::vector<ContactGeometry>& contacts,
                                 const std::vector<double>& radius, const std::vector<int>& z,
                                 const ContactLaw& law, double volume_m3, double pressure_Pa,
                                 double drag_rel, Preconditioner pc, int nthreads) {
  threads = nthreads;
  n_ = static_cast<int>(radius.size());
  const long nc = static_cast<long>(contacts.size());
  rows_.resize(nc);
  fa_.resize(nc);
  neck_.resize(nc);
  std::vector<long> oor(nthreads, 0);
  std::vector<double> eta_sum(nthreads, 0);
  // Law pass: independent per contact.
#pragma omp parallel num_threads(nthreads)
  {
    const int tid = omp_get_thread_num();
    const auto [c0, c1] = chunk(nc, tid, omp_get_num_threads());
    long o = 0;
    double es = 0;
    for (long c = c0; c < c1; ++c) {
      const ContactGeometry& g = contacts[c];
      const double ri = radius[g.i], rj = radius[g.j], rij = g.rij;
      const ContactCoefficients k = law.evaluate(ri, rj, rij, z[g.i], z[g.j]);
      const double inv = 1 / rij;
      const double ai = (rij * rij + ri * ri - rj * rj) * 0.5 * inv;
      rows_[c] = {g.i, g.j, g.d.x() * inv, g.d.y() * inv, g.d.z() * inv, rij, ai, rij - ai,
                  k.eta_n, k.eta_t};
      fa_[c] = k.sintering_force_N;
      neck_[c] = k.neck_ratio;
      o += k.out_of_range;
      es += k.eta_n;
    }
    oor[tid] = o;
    eta_sum[tid] = es;
  }
  out_of_range = 0;
  double es = 0;
  for (int t = 0; t < nthreads; ++t) out_of_range += oor[t], es += eta_sum[t];
  mean_eta_n = nc ? es / nc : 0;
  drag = drag_rel * mean_eta_n;

  // Incidence lists (serial: cheap, and fixes the gather order).
  inc_start_.assign(n_ + 1, 0);
  for (const ContactRow& r : rows_) ++inc_start_[r.i + 1], ++inc_start_[r.j + 1];
  for (int i = 0; i < n_; ++i) inc_start_[i + 1] += inc_start_[i];
  inc_.resize(2 * nc);
  {
    std::vector<int> fill(inc_start_.begin(), inc_start_.end() - 1);
    for (long c = 0; c < nc; ++c) {
      inc_[fill[rows_[c].i]++] = static_cast<int>(c);
      inc_[fill[rows_[c].j]++] = static_cast<int>(c) | (1 << 31);
    }
  }
  r2_.resize(n_);
  for (int i = 0; i < n_; ++i) r2_[i] = radius[i] * radius[i];

  // Right-hand side b = -f and the preconditioner blocks, by per-particle gather.
  b_.setZero(dofs());
  pinv_.resize(n_);
  singular_particle = -1;
  std::vector<double> box_diag(nthreads, 0), box_rhs(nthreads, 0);
  std::vector<int> sing(nthreads, -1);
#pragma omp parallel num_threads(nthreads)
  {
    const int tid = omp_get_thread_num();
    const auto [i0, i1] = chunk(n_, tid, omp_get_num_threads());
    for (long i = i0; i < i1; ++i) {
      Vec3 f = Vec3::Zero();
      Eigen::Matrix<double, 6, 6> B = Eigen::Matrix<double, 6, 6>::Zero();
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const int c = inc_[k] & 0x7fffffff;
        const bool jside = inc_[k] < 0;
        const ContactRow& r = rows_[c];
        const Vec3 n(r.nx, r.ny, r.nz);
        // f_u: -F_a n on i, +F_a n on j (B^T n; the rotational part n x n vanishes).
        f += (jside ? fa_[c] : -fa_[c]) * n;
        const Eigen::Matrix3d P = n * n.transpose();
        const Eigen::Matrix3d T = Eigen::Matrix3d::Identity() - P;
        const double a = jside ? r.aj : r.ai;
        B.block<3, 3>(0, 0) += r.eta_n * P + r.eta_t * T;
        B.block<3, 3>(0, 3) += (jside ? a : -a) * r.eta_t * cross_matrix(n);
        B.block<3, 3>(3, 3) += a * a * r.eta_t * T;
      }
      b_.segment<3>(6 * i) = -f;
      if (pc == Preconditioner::jacobi) {
        Eigen::Matrix<double, 6, 6> D = Eigen::Matrix<double, 6, 6>::Zero();
        for (int d = 0; d < 6; ++d) {
          const double v = B(d, d) + (d < 3 ? drag : drag * r2_[i]);
          D(d, d) = v > 0 ? 1 / v : 0;
          if (!(v > 0) && sing[tid] < 0) sing[tid] = static_cast<int>(i);
        }
        pinv_[i] = D;
        continue;
      }
      B.block<3, 3>(3, 0) = B.block<3, 3>(0, 3).transpose();
      for (int d = 0; d < 3; ++d) B(d, d) += drag, B(d + 3, d + 3) += drag * r2_[i];
      // Rotational and translational entries differ by ~R^2 in scale: test definiteness on the
      // unit-diagonal scaling S B S.
      const Eigen::Matrix<double, 6, 1> dg = B.diagonal();
      if (!(dg.minCoeff() > 0)) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        pinv_[i].setZero();
        continue;
      }
      const Eigen::Matrix<double, 6, 1> sc = dg.cwiseSqrt().cwiseInverse();
      const Eigen::Matrix<double, 6, 6> Bs = sc.asDiagonal() * B * sc.asDiagonal();
      Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(Bs);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12)) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        pinv_[i].setZero();
      } else {
        pinv_[i] = sc.asDiagonal() * ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity()) * sc.asDiagonal();
      }
    }
    // Box row: sum_c len (eta_n len) and the rhs -(sum_c F_a len + 3 V p).
    const auto [c0, c1] = chunk(nc, tid, omp_get_num_threads());
    double kd = 0, kb = 0;
    for (long c = c0; c < c1; ++c) {
      kd += rows_[c].eta_n * rows_[c].len * rows_[c].len;
      kb += fa_[c] * rows_[c].len;
    }
    box_diag[tid] = kd;
    box_rhs[tid] = kb;
  }
  for (int t = 0; t < nthreads; ++t)
    if (sing[t] >= 0) { singular_particle = sing[t]; break; }
  double kd = 0, kb = 0;
  for (int t = 0; t < nthreads; ++t) kd += box_diag[t], kb += box_rhs[t];
  drag_box = drag_rel * kd;
  b_[dofs() - 1] = -(kb + 3 * volume_m3 * pressure_Pa);
  pinv_box_ = (kd + drag_box) > 0 ? 1 / (kd + drag_box) : 0;
  w_.resize(3 * nc);
  e_part_.resize(nthreads);
}

void QuasiStaticSystem::apply(const double* q, double* y) const {
  const long nc = static_cast<long>(rows_.size());
  const double edot = q[dofs() - 1];
  double* w = w_.data();
  // Zeroed each call: a region may start fewer threads than requested (nesting, OMP_DYNAMIC).
  std::fill(e_part_.begin(), e_part_.end(), 0.0);
#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num(), nt = omp_get_num_threads();
    const auto [c0, c1] = chunk(nc, tid, nt);
    double e = 0;
    for (long c = c0; c < c1; ++c) {
      const ContactRow& r = rows_[c];
      const double* qi = q + 6 * r.i;
      const double* qj = q + 6 * r.j;
      // v = edot len n + (u_j - u_i) - (a_i w_i + a_j w_j) x n
      const double ox = r.ai * qi[3] + r.aj * qj[3], oy = r.ai * qi[4] + r.aj * qj[4],
                   oz = r.ai * qi[5] + r.aj * qj[5];
      const double vx = edot * r.len * r.nx + qj[0] - qi[0] - (oy * r.nz - oz * r.ny);
      const double vy = edot * r.len * r.ny + qj[1] - qi[1] - (oz * r.nx - ox * r.nz);
      const double vz = edot * r.len * r.nz + qj[2] - qi[2] - (ox * r.ny - oy * r.nx);
      const double vn = vx * r.nx + vy * r.ny + vz * r.nz;
      const double dn = (r.eta_n - r.eta_t) * vn;
      w[3 * c] = r.eta_t * vx + dn * r.nx;
      w[3 * c + 1] = r.eta_t * vy + dn * r.ny;
      w[3 * c + 2] = r.eta_t * vz + dn * r.nz;
      e += r.len * r.eta_n * vn;
    }
    e_part_[tid] = e;
#pragma omp barrier
    const auto [i0, i1] = chunk(n_, tid, nt);
    for (long i = i0; i < i1; ++i) {
      double fx = 0, fy = 0, fz = 0, tx = 0, ty = 0, tz = 0;
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const int c = inc_[k] & 0x7fffffff;
        const bool jside = inc_[k] < 0;
        const ContactRow& r = rows_[c];
        const double wx = w[3 * c], wy = w[3 * c + 1], wz = w[3 * c + 2];
        const double a = jside ? r.aj : r.ai;
        if (jside) fx += wx, fy += wy, fz += wz;
        else fx -= wx, fy -= wy, fz -= wz;
        // rotational part: a (w x n)
        tx += a * (wy * r.nz - wz * r.ny);
        ty += a * (wz * r.nx - wx * r.nz);
        tz += a * (wx * r.ny - wy * r.nx);
      }
      const double* qi = q + 6 * i;
      double* yi = y + 6 * i;
      const double dr = drag * r2_[i];
      yi[0] = fx + drag * qi[0];
      yi[1] = fy + drag * qi[1];
      yi[2] = fz + drag * qi[2];
      yi[3] = tx + dr * qi[3];
      yi[4] = ty + dr * qi[4];
      yi[5] = tz + dr * qi[5];
    }
  }
  double e = 0;
  for (int t = 0; t < threads; ++t) e += e_part_[t];
  y[dofs() - 1] = e + drag_box * edot;
}

void QuasiStaticSystem::precondition(const double* r, double* z) const {
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long i = 0; i < n_; ++i) {
    Eigen::Map<const Eigen::Matrix<double, 6, 1>> ri(r + 6 * i);
    Eigen::Map<Eigen::Matrix<double, 6, 1>> zi(z + 6 * i);
    zi.noalias() = pinv_[i] * ri;
  }
  z[dofs() - 1] = pinv_box_ * r[dofs() - 1];
}

Vec3 QuasiStaticSystem::relative_velocity(std::size_t c, const double* q) const {
  const ContactRow& r = rows_[c];
  const Vec3 n(r.nx, r.ny, r.nz);
  const double* qi = q + 6 * r.i;
  const double* qj = q + 6 * r.j;
  const Vec3 ui(qi[0], qi[1], qi[2]), wi(qi[3], qi[4], qi[5]);
  const Vec3 uj(qj[0], qj[1], qj[2]), wj(qj[3], qj[4], qj[5]);
  return q[dofs() - 1] * r.len * n + (uj - ui) - (r.ai * wi + r.aj * wj).cross(n);
}

void QuasiStaticSystem::particle_forces(const double* q, std::vector<Vec3>& force,
                                        std::vector<Vec3>& torque) const {
  force.assign(n_, Vec3::Zero());
  torque.assign(n_, Vec3::Zero());
  for (std::size_t c = 0; c < rows_.size(); ++c) {
    const ContactRow& r = rows_[c];
    const Vec3 n(r.nx, r.ny, r.nz);
    const Vec3 v = relative_velocity(c, q);
    const double vn = v.dot(n);
    const Vec3 vt = v - vn * n;
    const Vec3 fi = (fa_[c] + r.eta_n * vn) * n + r.eta_t * vt;  // MODEL.md section 4
    force[r.i] += fi;
    force[r.j] -= fi;
    torque[r.i] += r.ai * n.cross(r.eta_t * vt);
    torque[r.j] += r.aj * n.cross(r.eta_t * vt);
  }
}

}  // namespace sinter

// ---- Eigen glue: the matrix-free operator and the preconditioner for ConjugateGradient ----
namespace sinter {
class KOperator;
}
namespace Eigen::internal {
template <>
struct traits<sinter::KOperator> : public traits<Eigen::SparseMatrix<double>> {};
}  // namespace Eigen::internal

namespace sinter {
class KOperator : public Eigen::EigenBase<KOperator> {
 public:
  using Scalar = double;
  using RealScalar = double;
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic, IsRowMajor = false };
  explicit KOperator(const QuasiStaticSystem& s) : sys(&s), scratch(s.dofs()) {}
  Eigen::Index rows() const { return sys->dofs(); }
  Eigen::Index cols() const { return sys->dofs(); }
  template <typename Rhs>
  Eigen::Product<KOperator, Rhs, Eigen::AliasFreeProduct> operator*(const Eigen::MatrixBase<Rhs>& x) const {
    return Eigen::Product<KOperator, Rhs, Eigen::AliasFreeProduct>(*this, x.derived());
  }
  const QuasiStaticSystem* sys;
  mutable Eigen::VectorXd scratch;
};

// Preconditioner in the shape Eigen's iterative solvers expect (as DiagonalPreconditioner).
class SystemPreconditioner {
 public:
  using Scalar = double;
  using StorageIndex = int;
  enum { ColsAtCompileTime = Eigen::Dynamic, MaxColsAtCompileTime = Eigen::Dynamic };
  SystemPreconditioner() = default;
  template <typename M> explicit SystemPreconditioner(const M& m) { compute(m); }
  template <typename M> SystemPreconditioner& analyzePattern(const M&) { return *this; }
  template <typename M> SystemPreconditioner& factorize(const M& m) { return compute(m); }
  template <typename M> SystemPreconditioner& compute(const M& m) { sys = m.sys; return *this; }
  template <typename Rhs, typename Dest> void _solve_impl(const Rhs& b, Dest& x) const {
    const Eigen::Ref<const Eigen::VectorXd> bb(b);  // no copy when contiguous
    x.resize(bb.size());
    sys->precondition(bb.data(), x.data());
  }
  template <typename Rhs>
  inline const Eigen::Solve<SystemPreconditioner, Rhs> solve(const Eigen::MatrixBase<Rhs>& b) const {
    return Eigen::Solve<SystemPreconditioner, Rhs>(*this, b.derived());
  }
  Eigen::ComputationInfo info() { return Eigen::Success; }
  Eigen::Index rows() const { return sys->dofs(); }
  Eigen::Index cols() const { return sys->dofs(); }
  const QuasiStaticSystem* sys = nullptr;
};
}  // namespace sinter

namespace Eigen::internal {
template <typename Rhs>
struct generic_product_impl<sinter::KOperator, Rhs, SparseShape, DenseShape, GemvProduct>
    : generic_product_impl_base<sinter::KOperator, Rhs, generic_product_impl<sinter::KOperator, Rhs>> {
  using Scalar = typename Product<sinter::KOperator, Rhs>::Scalar;
  template <typename Dest>
  static void scaleAndAddTo(Dest& dst, const sinter::KOperator& lhs, const Rhs& rhs, const Scalar& alpha) {
    const Eigen::Ref<const Eigen::VectorXd> x(rhs);  // no copy when contiguous
    lhs.sys->apply(x.data(), lhs.scratch.data());
    dst.noalias() += alpha * lhs.scratch;
  }
};
}  // namespace Eigen::internal

namespace sinter {
SolveReport solve(const QuasiStaticSystem& sys, Eigen::VectorXd& q, double tolerance,
                  int max_iterations) {
  SolveReport rep;
  KOperator K(sys);
  Eigen::ConjugateGradient<KOperator, Eigen::Lower | Eigen::Upper, SystemPreconditioner> cg;
  cg.setTolerance(tolerance);
  cg.setMaxIterations(max_iterations);
  cg.compute(K);
  if (q.size() != sys.dofs()) q.setZero(sys.dofs());
  // Project out the mean translation of the guess (the null mode without drag).
  const int n = sys.particles();
  if (n > 0) {
    Vec3 mean = Vec3::Zero();
    for (int i = 0; i < n; ++i) mean += q.segment<3>(6 * i);
    mean /= n;
    for (int i = 0; i < n; ++i) q.segment<3>(6 * i) -= mean;
  }
  Eigen::VectorXd x = cg.solveWithGuess(sys.rhs(), q);
  rep.iterations = static_cast<int>(cg.iterations());
  rep.residual = cg.error();
  rep.converged = cg.info() == Eigen::Success;
  rep.finite = x.allFinite();
  if (n > 0 && rep.finite) {
    Vec3 mean = Vec3::Zero();
    for (int i = 0; i < n; ++i) mean += x.segment<3>(6 * i);
    mean /= n;
    for (int i = 0; i < n; ++i) x.segment<3>(6 * i) -= mean;
  }
  q = std::move(x);
  return rep;
}
}  // namespace sinter
