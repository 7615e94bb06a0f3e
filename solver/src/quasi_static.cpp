#include "sinter/quasi_static.hpp"

#include "law_pass.hpp"
#include "sinter/particle_preconditioner.hpp"

#include <omp.h>

#include <algorithm>
#include <stdexcept>

#include <Eigen/IterativeLinearSolvers>

namespace sinter {

namespace {
// Static contiguous ranges per thread: deterministic partial sums for a given thread count.
inline std::pair<long, long> chunk(long n, int tid, int nt) { return {n * tid / nt, n * (tid + 1) / nt}; }

// Smallest Cholesky pivot of the scaling diag(s)^-1/2 M diag(s)^-1/2 of a symmetric 3x3 M with
// determinant det (<= 0 or NaN: not positive definite).
inline double min_scaled_pivot(const Eigen::Matrix3d& M, double det, const Eigen::Vector3d& s) {
  if (!(s.minCoeff() > 0)) return -1;
  const double p0 = M(0, 0) / s[0];
  if (!(p0 > 0)) return -1;
  const double p1 = M(1, 1) / s[1] - M(0, 1) * M(0, 1) / (M(0, 0) * s[1]);
  if (!(p1 > 0)) return -1;
  const double p2 = det / (s[0] * s[1] * s[2] * p0 * p1);
  return std::min({p0, p1, p2});
}

// Inverse of a symmetric 3x3 by cofactors, given its determinant.
inline Eigen::Matrix3d sym_inverse(const Eigen::Matrix3d& M, double det) {
  const double c00 = M(1, 1) * M(2, 2) - M(1, 2) * M(1, 2), c01 = M(0, 2) * M(1, 2) - M(0, 1) * M(2, 2),
               c02 = M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1), c11 = M(0, 0) * M(2, 2) - M(0, 2) * M(0, 2),
               c12 = M(0, 1) * M(0, 2) - M(0, 0) * M(1, 2), c22 = M(0, 0) * M(1, 1) - M(0, 1) * M(0, 1);
  const double id = 1 / det;
  Eigen::Matrix3d r;
  r << c00 * id, c01 * id, c02 * id, c01 * id, c11 * id, c12 * id, c02 * id, c12 * id, c22 * id;
  return r;
}

// M with its strict lower triangle replaced by the upper one (exactly symmetric).
inline Eigen::Matrix3d sym_upper(Eigen::Matrix3d M) {
  M(1, 0) = M(0, 1), M(2, 0) = M(0, 2), M(2, 1) = M(1, 2);
  return M;
}

inline double sym_det(const Eigen::Matrix3d& M) {
  return M(0, 0) * (M(1, 1) * M(2, 2) - M(1, 2) * M(1, 2)) -
         M(0, 1) * (M(0, 1) * M(2, 2) - M(0, 2) * M(1, 2)) +
         M(0, 2) * (M(0, 1) * M(1, 2) - M(0, 2) * M(1, 1));
}
}  // namespace

double detail::block_pivot_floor(const Eigen::Matrix3d& A, const Eigen::Matrix3d& D, double drag_u,
                                 double drag_w) {
  // Block = PSD contact part + diag(drag_u I, drag_w I): its unit-diagonal scaling has every
  // eigenvalue (so every Cholesky pivot) >= f. Half of f is a safe test down to round-off.
  const double f = std::min(drag_u / A.diagonal().maxCoeff(), drag_w / D.diagonal().maxCoeff());
  if (!(f > 0)) return 1e-12;
  return std::clamp(0.5 * f, 1e-15, 1e-12);
}

bool detail::invert_spd_block(const Eigen::Matrix3d& A, const Eigen::Matrix3d& C,
                              const Eigen::Matrix3d& D, Eigen::Matrix<double, 6, 6>& out,
                              double pivot_floor) {
  // Pivots are scaled by the block's own diagonal, as a Cholesky of the unit-diagonal 6x6 would
  // see them (translational and rotational entries differ by ~R^2).
  const double detA = sym_det(A);
  if (!(min_scaled_pivot(A, detA, A.diagonal()) > pivot_floor)) return false;
  const Eigen::Matrix3d Ai = sym_inverse(A, detA);
  const Eigen::Matrix3d G = Ai * C;                                        // A^-1 C
  const Eigen::Matrix3d S = D - sym_upper(C.transpose() * G);
  const double detS = sym_det(S);
  if (!(min_scaled_pivot(S, detS, D.diagonal()) > pivot_floor)) return false;
  const Eigen::Matrix3d Si = sym_inverse(S, detS);
  const Eigen::Matrix3d H = G * Si;
  out.block<3, 3>(0, 0) = sym_upper(Ai + H * G.transpose());
  out.block<3, 3>(0, 3) = -H;
  out.block<3, 3>(3, 0) = -H.transpose();
  out.block<3, 3>(3, 3) = Si;
  return true;
}

void QuasiStaticSystem::assemble(const std::vector<ContactGeometry>& contacts,
                                 const std::vector<double>& radius, const std::vector<int>& z,
                                 const ContactLaw& law, double volume_m3, double pressure_Pa,
                                 double drag_rel, Preconditioner pc, int nthreads) {
  assemble_law(contacts, radius, z, law, drag_rel, nthreads);
  assemble_incidence_rhs(radius, volume_m3, pressure_Pa, drag_rel);
  assemble_preconditioner(pc);
}

void QuasiStaticSystem::assemble_law(const std::vector<ContactGeometry>& contacts,
                                     const std::vector<double>& radius, const std::vector<int>& z,
                                     const ContactLaw& law_in, double drag_rel, int nthreads) {
  if ((law_kernel == LawKernel::avx2 && !detail::cpu_has_avx2()) ||
      (law_kernel == LawKernel::avx512 && !detail::cpu_has_avx512()))
    throw std::runtime_error("law kernel: this CPU lacks the instructions of the kernel asked for");
  threads = nthreads;
  n_ = static_cast<int>(radius.size());
  const long nc = static_cast<long>(contacts.size());
  rows_.resize(nc);
  fa_.resize(nc);
  neck_.resize(nc);
  // Incidence ranges from z if it counts the contacts (sum 2 nc, checked again while filling).
  inc_start_.resize(n_ + 1);
  inc_start_[0] = 0;
  int zmin = 0;
  for (int i = 0; i < n_; ++i) inc_start_[i + 1] = inc_start_[i] + z[i], zmin = std::min(zmin, z[i]);
  z_counts_ = zmin >= 0 && inc_start_[n_] == 2 * nc;
  // Z and its blend weight by z_i + z_j: Z is a half-integer (pair_mean) or one value per step,
  // so a table of the few values replaces the quartic per contact (same numbers bit for bit).
  int zmax = 0;
  for (int v : z) zmax = std::max(zmax, v);
  zw_.resize(2 * static_cast<std::size_t>(zmax) + 1);
  for (std::size_t k = 0; k < zw_.size(); ++k) {
    const double zc = law_in.contact_z_of(static_cast<double>(k), 0.0);
    zw_[k] = {zc, z_blend_weight(zc)};
  }
  std::vector<long> oor(nthreads, 0);
  std::vector<OutOfRangeClasses> oor_classes(nthreads);
  std::vector<double> eta_sum(nthreads, 0), box_diag(nthreads, 0), box_rhs(nthreads, 0);
  // Independent per contact; per-thread sums over fixed chunks, added in thread order.
#pragma omp parallel num_threads(nthreads)
  {
    const int tid = omp_get_thread_num();
    const auto [c0, c1] = chunk(nc, tid, omp_get_num_threads());
    const detail::LawSums sums =
        detail::law_pass({contacts.data(), radius.data(), z.data(), zw_.data(), &law_in},
                         {rows_.data(), fa_.data(), neck_.data()}, c0, c1, law_kernel);
    oor[tid] = sums.out_of_range;
    oor_classes[tid] = sums.out_of_range_classes;
    eta_sum[tid] = sums.eta;
    box_diag[tid] = sums.box_diag;
    box_rhs[tid] = sums.box_rhs;
  }
  out_of_range = 0;
  out_of_range_classes = {};
  double es = 0;
  box_diag_ = box_rhs_ = 0;
  for (int t = 0; t < nthreads; ++t)
    out_of_range += oor[t], out_of_range_classes += oor_classes[t], es += eta_sum[t], box_diag_ += box_diag[t],
    box_rhs_ += box_rhs[t];
  mean_eta_n = nc ? es / nc : 0;
  drag = drag_rel * mean_eta_n;
  drag_rot = std::max(drag_rel, rotational_drag_rel) * mean_eta_n;
}

bool QuasiStaticSystem::fill_incidence_rhs() {
  // Each thread owns a range of particles: it scans every contact in order and files those of
  // its particles, then sums each particle's rhs over its incidence list. Both orders are the
  // contact order, so the lists and the sums are those of a serial scatter for any thread count.
  const long nc = static_cast<long>(rows_.size());
  const ContactRow* __restrict row = rows_.data();
  const double* __restrict fa = fa_.data();
  const int* __restrict start = inc_start_.data();
  int* __restrict fill = fill_.data();
  int* __restrict inc = inc_.data();
  double* __restrict b = b_.data();
  bool ok = true;
#pragma omp parallel num_threads(threads) reduction(&& : ok)
  {
    const auto [p0, p1] = chunk(n_, omp_get_thread_num(), omp_get_num_threads());
    for (long c = 0; c < nc && ok; ++c) {
      const int i = row[c].i, j = row[c].j;
      if (i >= p0 && i < p1) {
        const int k = fill[i]++;
        if (k >= start[i + 1]) ok = false;  // counts were not the contacts
        else inc[k] = static_cast<int>(c);
      }
      if (j >= p0 && j < p1) {
        const int k = fill[j]++;
        if (k >= start[j + 1]) ok = false;
        else inc[k] = static_cast<int>(c) | (1 << 31);
      }
    }
    for (long p = p0; p < p1 && ok; ++p) {
      double bx = 0, by = 0, bz = 0;
      for (int k = start[p]; k < fill[p]; ++k) {
        const ContactRow& r = row[inc[k] & 0x7fffffff];
        const double f = fa[inc[k] & 0x7fffffff];
        // -(-F_a n) on i, -(+F_a n) on j
        if (inc[k] < 0) bx -= f * r.nx, by -= f * r.ny, bz -= f * r.nz;
        else bx += f * r.nx, by += f * r.ny, bz += f * r.nz;
      }
      b[6 * p] = bx, b[6 * p + 1] = by, b[6 * p + 2] = bz;
    }
  }
  return ok;
}

void QuasiStaticSystem::assemble_incidence_rhs(const std::vector<double>& radius, double volume_m3,
                                               double pressure_Pa, double drag_rel) {
  const long nc = static_cast<long>(rows_.size());
  // Incidence lists by a counting sort (fixes the gather order: contact order), and the rhs
  // b_u = -sum F_a (+-n) summed per particle in the same order.
  // The counts are z when it counts each particle's contacts (the law pass checked its sum);
  // a fill that would overrun a particle's range falls back to counting the rows.
  b_.setZero(dofs());
  inc_.resize(2 * nc);
  bool filled = false;
  if (z_counts_) {
    fill_.assign(inc_start_.begin(), inc_start_.end() - 1);
    filled = fill_incidence_rhs();
    if (!filled) b_.setZero(dofs());
  }
  if (!filled) {
    inc_start_.assign(n_ + 1, 0);
    for (const ContactRow& r : rows_) ++inc_start_[r.i + 1], ++inc_start_[r.j + 1];
    for (int i = 0; i < n_; ++i) inc_start_[i + 1] += inc_start_[i];
    fill_.assign(inc_start_.begin(), inc_start_.end() - 1);
    fill_incidence_rhs();
  }
  r2_.resize(n_);
  for (int i = 0; i < n_; ++i) r2_[i] = radius[i] * radius[i];
  drag_box = drag_rel * box_diag_;
  b_[dofs() - 1] = -(box_rhs_ + 3 * volume_m3 * pressure_Pa);
  pinv_box_ = (box_diag_ + drag_box) > 0 ? 1 / (box_diag_ + drag_box) : 0;
  w_.resize(3 * nc);
  e_part_.resize(threads);
}

void QuasiStaticSystem::assemble_preconditioner(Preconditioner pc) {
  ic_ = pc == Preconditioner::incomplete_cholesky;
  if (ic_) dinv_.resize(n_);
  pinv_.resize(n_);
  singular_particle = -1;
  std::vector<int> sing(threads, -1);
#pragma omp parallel num_threads(threads)
  {
    const int tid = omp_get_thread_num();
    const auto [i0, i1] = chunk(n_, tid, omp_get_num_threads());
    for (long i = i0; i < i1; ++i) {
      // The 21 distinct entries of the diagonal block as scalar sums over the contacts:
      // B_uu = (sum eta_t) I + sum (eta_n - eta_t) n n^T, B_uw = [sum +-a eta_t n]x,
      // B_ww = (sum a^2 eta_t) I - sum a^2 eta_t n n^T; plus the drag on the diagonal.
      double st = 0, sw = 0, cx = 0, cy = 0, cz = 0;
      double u00 = 0, u01 = 0, u02 = 0, u11 = 0, u12 = 0, u22 = 0;
      double w00 = 0, w01 = 0, w02 = 0, w11 = 0, w12 = 0, w22 = 0;
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const int c = inc_[k] & 0x7fffffff;
        const bool jside = inc_[k] < 0;
        const ContactRow& r = rows_[c];
        const double nx = r.nx, ny = r.ny, nz = r.nz;
        const double a = jside ? r.aj : r.ai;
        const double e = r.eta_n - r.eta_t, g = a * a * r.eta_t, h = (jside ? a : -a) * r.eta_t;
        st += r.eta_t;
        sw += g;
        cx += h * nx, cy += h * ny, cz += h * nz;
        const double xx = nx * nx, xy = nx * ny, xz = nx * nz, yy = ny * ny, yz = ny * nz, zz = nz * nz;
        u00 += e * xx, u01 += e * xy, u02 += e * xz, u11 += e * yy, u12 += e * yz, u22 += e * zz;
        w00 += g * xx, w01 += g * xy, w02 += g * xz, w11 += g * yy, w12 += g * yz, w22 += g * zz;
      }
      const double du = st + drag, dw = sw + drag_rot * r2_[i];
      Eigen::Matrix<double, 6, 6>& P = pinv_[i];
      if (pc == Preconditioner::jacobi) {
        const double d[6] = {du + u00, du + u11, du + u22, dw - w00, dw - w11, dw - w22};
        P.setZero();
        for (int k = 0; k < 6; ++k) {
          P(k, k) = d[k] > 0 ? 1 / d[k] : 0;
          if (!(d[k] > 0) && sing[tid] < 0) sing[tid] = static_cast<int>(i);
        }
        continue;
      }
      Eigen::Matrix3d A, C, D;
      A << du + u00, u01, u02, u01, du + u11, u12, u02, u12, du + u22;
      C << 0, -cz, cy, cz, 0, -cx, -cy, cx, 0;
      D << dw - w00, -w01, -w02, -w01, dw - w11, -w12, -w02, -w12, dw - w22;
      if (ic_) dinv_[i] << A, C, C.transpose(), D;  // K_ii, modified by factor_incomplete
      if (!detail::invert_spd_block(A, C, D, P, detail::block_pivot_floor(A, D, drag, drag_rot * r2_[i]))) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        P.setZero();
      }
    }
  }
  for (int t = 0; t < threads; ++t)
    if (sing[t] >= 0) { singular_particle = sing[t]; break; }
  if (ic_) factor_incomplete();
}

namespace {
// One side of a contact row: B y = s u + a (n x w) on that particle's (u, w); B^T f = [s f; a (f x n)].
struct RowSide {
  double s, a;
};
inline RowSide row_side(const ContactRow& r, bool jside) { return jside ? RowSide{1, r.aj} : RowSide{-1, r.ai}; }
inline Eigen::Matrix<double, 6, 3> row_side_transpose(const ContactRow& r, RowSide sd) {
  Eigen::Matrix<double, 6, 3> bt;
  bt.topRows<3>() = sd.s * Eigen::Matrix3d::Identity();
  bt.bottomRows<3>() << 0, r.nz, -r.ny, -r.nz, 0, r.nx, r.ny, -r.nx, 0;  // -[n]x, times a below
  bt.bottomRows<3>() *= sd.a;
  return bt;
}
// acc += B_i^T D B_o y_o: the coupling block K_io of contact r applied to y_o.
inline void add_coupling(const ContactRow& r, RowSide si, RowSide so, const double* y, double* acc) {
  const double vx = so.s * y[0] + so.a * (r.ny * y[5] - r.nz * y[4]);
  const double vy = so.s * y[1] + so.a * (r.nz * y[3] - r.nx * y[5]);
  const double vz = so.s * y[2] + so.a * (r.nx * y[4] - r.ny * y[3]);
  const double dn = (r.eta_n - r.eta_t) * (vx * r.nx + vy * r.ny + vz * r.nz);
  const double fx = r.eta_t * vx + dn * r.nx, fy = r.eta_t * vy + dn * r.ny, fz = r.eta_t * vz + dn * r.nz;
  acc[0] += si.s * fx;
  acc[1] += si.s * fy;
  acc[2] += si.s * fz;
  acc[3] += si.a * (fy * r.nz - fz * r.ny);
  acc[4] += si.a * (fz * r.nx - fx * r.nz);
  acc[5] += si.a * (fx * r.ny - fy * r.nx);
}
}  // namespace

// D~_i = K_ii - sum over lower partners o in i's range of K_io D~_o^-1 K_oi, one term per contact
// (a pair met twice, through two images, adds no cross term: any positive definite D~ gives a
// valid preconditioner). A pivot that is not positive definite keeps K_ii (block-Jacobi there).
void QuasiStaticSystem::factor_incomplete() {
  const long ranges = (n_ + ic_range - 1) / ic_range;
  std::vector<long> fallback(ranges, 0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long g = 0; g < ranges; ++g) {
    const int r0 = static_cast<int>(g * ic_range), r1 = std::min(n_, r0 + ic_range);
    for (int i = r0; i < r1; ++i) {
      Eigen::Matrix<double, 6, 6> S = dinv_[i];
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const ContactRow& r = rows_[inc_[k] & 0x7fffffff];
        const bool jside = inc_[k] < 0;
        const int o = jside ? r.i : r.j;
        if (o >= i || o < r0) continue;
        const Eigen::Matrix<double, 6, 3> bi = row_side_transpose(r, row_side(r, jside));
        const Eigen::Matrix<double, 6, 3> bo = row_side_transpose(r, row_side(r, !jside));
        const Eigen::Vector3d n(r.nx, r.ny, r.nz);
        const Eigen::Matrix3d Dm = r.eta_t * Eigen::Matrix3d::Identity() + (r.eta_n - r.eta_t) * n * n.transpose();
        const Eigen::Matrix3d T = Dm * (bo.transpose() * dinv_[o] * bo) * Dm;
        S.noalias() -= bi * T * bi.transpose();
      }
      const Eigen::Matrix3d A = S.topLeftCorner<3, 3>(), C = S.topRightCorner<3, 3>(), D = S.bottomRightCorner<3, 3>();
      if (!detail::invert_spd_block(A, C, D, dinv_[i], detail::block_pivot_floor(A, D, drag, drag_rot * r2_[i]))) {
        dinv_[i] = pinv_[i];
        ++fallback[g];
      }
    }
  }
  ic_fallback_rows = 0;
  for (long f : fallback) ic_fallback_rows += f;
}

// z = P^-1 r with P = (D~ + L) D~^-1 (D~ + L^T), each range on its own: forward
// y_i = D~_i^-1 (r_i - sum_{o<i} K_io y_o), then backward z_i = y_i - D~_i^-1 sum_{o>i} K_io z_o
// (y held in z).
void QuasiStaticSystem::precondition_incomplete(const double* r, double* z) const {
  const long ranges = (n_ + ic_range - 1) / ic_range;
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long g = 0; g < ranges; ++g) {
    const int r0 = static_cast<int>(g * ic_range), r1 = std::min(n_, r0 + ic_range);
    for (int i = r0; i < r1; ++i) {
      Eigen::Matrix<double, 6, 1> acc = Eigen::Matrix<double, 6, 1>::Zero();
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const ContactRow& row = rows_[inc_[k] & 0x7fffffff];
        const bool jside = inc_[k] < 0;
        const int o = jside ? row.i : row.j;
        if (o >= i || o < r0) continue;
        add_coupling(row, row_side(row, jside), row_side(row, !jside), z + 6 * o, acc.data());
      }
      Eigen::Map<Eigen::Matrix<double, 6, 1>>(z + 6 * i).noalias() =
          dinv_[i] * (Eigen::Map<const Eigen::Matrix<double, 6, 1>>(r + 6 * i) - acc);
    }
    for (int i = r1 - 1; i >= r0; --i) {
      Eigen::Matrix<double, 6, 1> acc = Eigen::Matrix<double, 6, 1>::Zero();
      for (int k = inc_start_[i]; k < inc_start_[i + 1]; ++k) {
        const ContactRow& row = rows_[inc_[k] & 0x7fffffff];
        const bool jside = inc_[k] < 0;
        const int o = jside ? row.i : row.j;
        if (o <= i || o >= r1) continue;
        add_coupling(row, row_side(row, jside), row_side(row, !jside), z + 6 * o, acc.data());
      }
      Eigen::Map<Eigen::Matrix<double, 6, 1>>(z + 6 * i).noalias() -= dinv_[i] * acc;
    }
  }
  z[dofs() - 1] = pinv_box_ * r[dofs() - 1];  // the box keeps its diagonal (as with Cholesky)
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
      const double vx = edot * r.len() * r.nx + qj[0] - qi[0] - (oy * r.nz - oz * r.ny);
      const double vy = edot * r.len() * r.ny + qj[1] - qi[1] - (oz * r.nx - ox * r.nz);
      const double vz = edot * r.len() * r.nz + qj[2] - qi[2] - (ox * r.ny - oy * r.nx);
      const double vn = vx * r.nx + vy * r.ny + vz * r.nz;
      const double dn = (r.eta_n - r.eta_t) * vn;
      w[3 * c] = r.eta_t * vx + dn * r.nx;
      w[3 * c + 1] = r.eta_t * vy + dn * r.ny;
      w[3 * c + 2] = r.eta_t * vz + dn * r.nz;
      e += r.len() * r.eta_n * vn;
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
      const double dr = drag_rot * r2_[i];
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
  if (ic_) return precondition_incomplete(r, z);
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
  return q[dofs() - 1] * r.len() * n + (uj - ui) - (r.ai * wi + r.aj * wj).cross(n);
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
  KOperator(const QuasiStaticSystem& s, const ParticlePreconditioner* d) : sys(&s), direct(d), scratch(s.dofs()) {}
  Eigen::Index rows() const { return sys->dofs(); }
  Eigen::Index cols() const { return sys->dofs(); }
  template <typename Rhs>
  Eigen::Product<KOperator, Rhs, Eigen::AliasFreeProduct> operator*(const Eigen::MatrixBase<Rhs>& x) const {
    return Eigen::Product<KOperator, Rhs, Eigen::AliasFreeProduct>(*this, x.derived());
  }
  const QuasiStaticSystem* sys;
  const ParticlePreconditioner* direct;  // null: the system's own (block-)Jacobi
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
  template <typename M> SystemPreconditioner& compute(const M& m) {
    sys = m.sys;
    direct = m.direct;
    return *this;
  }
  template <typename Rhs, typename Dest> void _solve_impl(const Rhs& b, Dest& x) const {
    const Eigen::Ref<const Eigen::VectorXd> bb(b);  // no copy when contiguous
    x.resize(bb.size());
    if (direct) {
      direct->solve(bb.data(), x.data());
      x[bb.size() - 1] = sys->box_preconditioner() * bb[bb.size() - 1];
    } else {
      sys->precondition(bb.data(), x.data());
    }
  }
  template <typename Rhs>
  inline const Eigen::Solve<SystemPreconditioner, Rhs> solve(const Eigen::MatrixBase<Rhs>& b) const {
    return Eigen::Solve<SystemPreconditioner, Rhs>(*this, b.derived());
  }
  Eigen::ComputationInfo info() { return Eigen::Success; }
  Eigen::Index rows() const { return sys->dofs(); }
  Eigen::Index cols() const { return sys->dofs(); }
  const QuasiStaticSystem* sys = nullptr;
  const ParticlePreconditioner* direct = nullptr;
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
void remove_mean_translation(Eigen::VectorXd& q, int n) {
  if (n <= 0) return;
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < n; ++i) mean += q.segment<3>(6 * i);
  mean /= n;
  for (int i = 0; i < n; ++i) q.segment<3>(6 * i) -= mean;
}

SolveReport solve(const QuasiStaticSystem& sys, Eigen::VectorXd& q, double tolerance,
                  int max_iterations, const ParticlePreconditioner* direct) {
  SolveReport rep;
  if (direct && (!direct->ready() || direct->dofs() != 6L * sys.particles())) direct = nullptr;
  KOperator K(sys, direct);
  Eigen::ConjugateGradient<KOperator, Eigen::Lower | Eigen::Upper, SystemPreconditioner> cg;
  cg.setTolerance(tolerance);
  cg.setMaxIterations(max_iterations);
  cg.compute(K);
  if (q.size() != sys.dofs()) q.setZero(sys.dofs());
  // Project out the mean translation of the guess (the null mode without drag).
  const int n = sys.particles();
  remove_mean_translation(q, n);
  Eigen::VectorXd x = cg.solveWithGuess(sys.rhs(), q);
  rep.iterations = static_cast<int>(cg.iterations());
  rep.residual = cg.error();
  rep.converged = cg.info() == Eigen::Success;
  rep.finite = x.allFinite();
  if (rep.finite) remove_mean_translation(x, n);
  q = std::move(x);
  return rep;
}
}  // namespace sinter

namespace sinter {
namespace {
// B of one side of a contact: v_rel = B_i q_i + B_j q_j, B_i = [-I, a_i [n]x], B_j = [I, a_j [n]x].
inline Eigen::Matrix<double, 3, 6> contact_side(const ContactRow& r, bool jside) {
  Eigen::Matrix<double, 3, 6> B;
  const double a = jside ? r.aj : r.ai, s = jside ? 1 : -1;
  B << s, 0, 0, 0, -a * r.nz, a * r.ny,
       0, s, 0, a * r.nz, 0, -a * r.nx,
       0, 0, s, -a * r.ny, a * r.nx, 0;
  return B;
}
inline Eigen::Matrix3d contact_damping(const ContactRow& r) {
  const Eigen::Vector3d n(r.nx, r.ny, r.nz);
  return r.eta_t * Eigen::Matrix3d::Identity() + (r.eta_n - r.eta_t) * n * n.transpose();
}
}  // namespace

void QuasiStaticSystem::particle_block(Eigen::SparseMatrix<double>& K) const {
  // Column block j holds its diagonal block (lower part) and, below it, B_k^T D B_j for each
  // partner k > j in ascending order (pairs met twice, e.g. through two images, are summed).
  const long n6 = 6L * n_;
  std::vector<std::vector<std::pair<int, int>>> above(n_);  // (partner, incidence entry)
  std::vector<int> partners(n_ + 1, 0);
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long j = 0; j < n_; ++j) {
    auto& a = above[j];
    for (int k = inc_start_[j]; k < inc_start_[j + 1]; ++k) {
      const ContactRow& r = rows_[inc_[k] & 0x7fffffff];
      const int other = inc_[k] < 0 ? r.i : r.j;
      if (other > j) a.emplace_back(other, inc_[k]);
    }
    std::sort(a.begin(), a.end());
    int distinct = 0;
    for (std::size_t m = 0; m < a.size(); ++m) distinct += m == 0 || a[m].first != a[m - 1].first;
    partners[j + 1] = distinct;
  }
  std::vector<long> col_start(n_ + 1, 0);  // first nonzero of column 6j
  for (int j = 0; j < n_; ++j) col_start[j + 1] = col_start[j] + 21 + 36L * partners[j + 1];
  K.resize(n6, n6);
  K.resizeNonZeros(col_start[n_]);
  int* outer = K.outerIndexPtr();
  int* inner = K.innerIndexPtr();
  double* val = K.valuePtr();
#pragma omp parallel for num_threads(threads) schedule(static)
  for (long j = 0; j < n_; ++j) {
    Eigen::Matrix<double, 6, 6> diag = Eigen::Matrix<double, 6, 6>::Zero();
    const double dr = drag_rot * r2_[j];
    for (int k = 0; k < 3; ++k) diag(k, k) = drag, diag(k + 3, k + 3) = dr;
    for (int k = inc_start_[j]; k < inc_start_[j + 1]; ++k) {
      const ContactRow& r = rows_[inc_[k] & 0x7fffffff];
      const auto B = contact_side(r, inc_[k] < 0);
      diag.noalias() += B.transpose() * contact_damping(r) * B;
    }
    // Off-diagonal blocks, one per distinct partner.
    const auto& a = above[j];
    std::vector<std::pair<int, Eigen::Matrix<double, 6, 6>>> off;
    for (std::size_t m = 0; m < a.size(); ++m) {
      const ContactRow& r = rows_[a[m].second & 0x7fffffff];
      const bool jside = a[m].second < 0;
      const Eigen::Matrix<double, 6, 6> blk =
          contact_side(r, !jside).transpose() * contact_damping(r) * contact_side(r, jside);
      if (m > 0 && a[m].first == a[m - 1].first) off.back().second += blk;
      else off.emplace_back(a[m].first, blk);
    }
    long p = col_start[j];
    for (int c = 0; c < 6; ++c) {
      outer[6 * j + c] = static_cast<int>(p);
      for (int rr = c; rr < 6; ++rr) inner[p] = static_cast<int>(6 * j + rr), val[p++] = diag(rr, c);
      for (const auto& [other, blk] : off)
        for (int rr = 0; rr < 6; ++rr) inner[p] = static_cast<int>(6 * other + rr), val[p++] = blk(rr, c);
    }
  }
  outer[n6] = static_cast<int>(col_start[n_]);
}

}  // namespace sinter
