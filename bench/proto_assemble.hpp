#pragma once
// Prototype of a faster QuasiStaticSystem::assemble, for measurement only (the solver's own
// assemble is in solver/src/quasi_static.cpp; see docs/benchmarks.md for the proposal).
// Same outputs (rows, sintering force, neck ratio, incidence lists, rhs, inverted 6x6 blocks);
// two changes in the per-particle gather:
//  1. accumulate the 21 distinct numbers of each diagonal block as sums of scalars
//     (sum eta_t, sum (eta_n - eta_t) n n^T, sum +-a eta_t n, sum a^2 eta_t, sum a^2 eta_t n n^T)
//     instead of adding three 3x3 matrices per contact end;
//  2. invert the block by its 3x3 structure, [A C; C^T D] with C = [c]x skew: closed-form 3x3
//     inverses of A and of the Schur complement S = D - C^T A^-1 C, instead of a pivoted 6x6
//     LDLT on the scaled block and a solve against the identity.
// Singularity test: the Cholesky pivots of the unit-diagonal scalings of A and S must exceed 1e-12
// (the solver tests the pivoted LDLT pivots of the scaled 6x6 block against the same bound).
#include <omp.h>

#include <Eigen/Core>
#include <Eigen/LU>
#include <algorithm>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"

namespace sinter::bench {

struct ProtoSystem {
  int n = 0;
  std::vector<ContactRow> rows;
  std::vector<double> fa, neck;
  std::vector<int> inc_start, inc;
  std::vector<Eigen::Matrix<double, 6, 6>> pinv;
  Eigen::VectorXd b;
  double mean_eta_n = 0, drag = 0;
  long out_of_range = 0;
  int singular_particle = -1;
};

inline std::pair<long, long> proto_chunk(long n, int tid, int nt) { return {n * tid / nt, n * (tid + 1) / nt}; }

// Smallest Cholesky pivot of the unit-diagonal scaling of a symmetric 3x3 matrix (<= 0: not SPD).
inline double min_scaled_pivot(const Eigen::Matrix3d& M, double det) {
  if (!(M(0, 0) > 0 && M(1, 1) > 0 && M(2, 2) > 0)) return -1;
  const double p2 = 1 - M(0, 1) * M(0, 1) / (M(0, 0) * M(1, 1));
  const double p3 = det / (M(0, 0) * M(1, 1) * M(2, 2) * p2);
  return std::min(p2, p3);
}

// Inverse of the SPD block [A C; C^T D], C = [c]x; false when (numerically) singular.
inline bool invert_block(const Eigen::Matrix3d& A, const Vec3& c, const Eigen::Matrix3d& D,
                         Eigen::Matrix<double, 6, 6>& out) {
  const double detA = A.determinant();
  if (!(min_scaled_pivot(A, detA) > 1e-12)) return false;
  const Eigen::Matrix3d Ai = A.inverse();
  Eigen::Matrix3d C;
  C << 0, -c.z(), c.y(), c.z(), 0, -c.x(), -c.y(), c.x(), 0;
  const Eigen::Matrix3d G = Ai * C;                  // A^-1 C
  const Eigen::Matrix3d S = D - C.transpose() * G;   // Schur complement (SPD if the block is)
  const double detS = S.determinant();
  if (!(min_scaled_pivot(S, detS) > 1e-12)) return false;
  const Eigen::Matrix3d Si = S.inverse();
  const Eigen::Matrix3d H = G * Si;
  out.block<3, 3>(0, 0) = Ai + H * G.transpose();
  out.block<3, 3>(0, 3) = -H;
  out.block<3, 3>(3, 0) = -H.transpose();
  out.block<3, 3>(3, 3) = Si;
  return true;
}

inline void proto_assemble(ProtoSystem& S, const std::vector<ContactGeometry>& contacts,
                           const std::vector<double>& radius, const std::vector<int>& z,
                           const ContactLaw& law, double volume_m3, double pressure_Pa,
                           double drag_rel, int nthreads) {
  S.n = static_cast<int>(radius.size());
  const int n = S.n;
  const long nc = static_cast<long>(contacts.size());
  S.rows.resize(nc);
  S.fa.resize(nc);
  S.neck.resize(nc);
  std::vector<long> oor(nthreads, 0);
  std::vector<double> eta_sum(nthreads, 0);
#pragma omp parallel num_threads(nthreads)
  {
    const int tid = omp_get_thread_num();
    const auto [c0, c1] = proto_chunk(nc, tid, omp_get_num_threads());
    long o = 0;
    double es = 0;
    for (long c = c0; c < c1; ++c) {
      const ContactGeometry& g = contacts[c];
      const double ri = radius[g.i], rj = radius[g.j], rij = g.rij;
      const ContactCoefficients k = law.evaluate(ri, rj, rij, z[g.i], z[g.j]);
      const double inv = 1 / rij;
      const double ai = (rij * rij + ri * ri - rj * rj) * 0.5 * inv;
      S.rows[c] = {g.i, g.j, g.d.x() * inv, g.d.y() * inv, g.d.z() * inv, rij, ai, rij - ai, k.eta_n, k.eta_t};
      S.fa[c] = k.sintering_force_N;
      S.neck[c] = k.neck_ratio;
      o += k.out_of_range;
      es += k.eta_n;
    }
    oor[tid] = o;
    eta_sum[tid] = es;
  }
  S.out_of_range = 0;
  double es = 0;
  for (int t = 0; t < nthreads; ++t) S.out_of_range += oor[t], es += eta_sum[t];
  S.mean_eta_n = nc ? es / nc : 0;
  S.drag = drag_rel * S.mean_eta_n;
  const double drag = S.drag;

  S.inc_start.assign(n + 1, 0);
  for (const ContactRow& r : S.rows) ++S.inc_start[r.i + 1], ++S.inc_start[r.j + 1];
  for (int i = 0; i < n; ++i) S.inc_start[i + 1] += S.inc_start[i];
  S.inc.resize(2 * nc);
  {
    std::vector<int> fill(S.inc_start.begin(), S.inc_start.end() - 1);
    for (long c = 0; c < nc; ++c) {
      S.inc[fill[S.rows[c].i]++] = static_cast<int>(c);
      S.inc[fill[S.rows[c].j]++] = static_cast<int>(c) | (1 << 31);
    }
  }

  S.b.setZero(6 * static_cast<Eigen::Index>(n) + 1);
  S.pinv.resize(n);
  S.singular_particle = -1;
  std::vector<double> box_diag(nthreads, 0), box_rhs(nthreads, 0);
  std::vector<int> sing(nthreads, -1);
#pragma omp parallel num_threads(nthreads)
  {
    const int tid = omp_get_thread_num();
    const auto [i0, i1] = proto_chunk(n, tid, omp_get_num_threads());
    for (long i = i0; i < i1; ++i) {
      double fx = 0, fy = 0, fz = 0, st = 0, sw = 0, cx = 0, cy = 0, cz = 0;
      double u00 = 0, u01 = 0, u02 = 0, u11 = 0, u12 = 0, u22 = 0;  // sum (eta_n - eta_t) n n^T
      double w00 = 0, w01 = 0, w02 = 0, w11 = 0, w12 = 0, w22 = 0;  // sum a^2 eta_t n n^T
      for (int k = S.inc_start[i]; k < S.inc_start[i + 1]; ++k) {
        const int c = S.inc[k] & 0x7fffffff;
        const bool jside = S.inc[k] < 0;
        const ContactRow& r = S.rows[c];
        const double nx = r.nx, ny = r.ny, nz = r.nz;
        const double f = jside ? S.fa[c] : -S.fa[c];
        fx += f * nx, fy += f * ny, fz += f * nz;
        const double a = jside ? r.aj : r.ai;
        const double e = r.eta_n - r.eta_t, g = a * a * r.eta_t, h = (jside ? a : -a) * r.eta_t;
        st += r.eta_t;
        sw += g;
        cx += h * nx, cy += h * ny, cz += h * nz;
        const double xx = nx * nx, xy = nx * ny, xz = nx * nz, yy = ny * ny, yz = ny * nz, zz = nz * nz;
        u00 += e * xx, u01 += e * xy, u02 += e * xz, u11 += e * yy, u12 += e * yz, u22 += e * zz;
        w00 += g * xx, w01 += g * xy, w02 += g * xz, w11 += g * yy, w12 += g * yz, w22 += g * zz;
      }
      S.b[6 * i] = -fx, S.b[6 * i + 1] = -fy, S.b[6 * i + 2] = -fz;
      const double du = st + drag, dw = sw + drag * radius[i] * radius[i];
      Eigen::Matrix3d A, D;
      A << du + u00, u01, u02, u01, du + u11, u12, u02, u12, du + u22;
      D << dw - w00, -w01, -w02, -w01, dw - w11, -w12, -w02, -w12, dw - w22;
      if (!invert_block(A, Vec3(cx, cy, cz), D, S.pinv[i])) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        S.pinv[i].setZero();
      }
    }
    const auto [c0, c1] = proto_chunk(nc, tid, omp_get_num_threads());
    double kd = 0, kb = 0;
    for (long c = c0; c < c1; ++c) {
      kd += S.rows[c].eta_n * S.rows[c].len * S.rows[c].len;
      kb += S.fa[c] * S.rows[c].len;
    }
    box_diag[tid] = kd;
    box_rhs[tid] = kb;
  }
  for (int t = 0; t < nthreads; ++t)
    if (sing[t] >= 0) { S.singular_particle = sing[t]; break; }
  double kd = 0, kb = 0;
  for (int t = 0; t < nthreads; ++t) kd += box_diag[t], kb += box_rhs[t];
  S.b[6 * static_cast<Eigen::Index>(n)] = -(kb + 3 * volume_m3 * pressure_Pa);
}

}  // namespace sinter::bench
