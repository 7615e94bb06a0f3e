#pragma once
// The solver's previous QuasiStaticSystem::assemble (until commit 34dd958: 3x3 Eigen block
// updates per contact end, then a pivoted LDLT of each unit-diagonal-scaled 6x6 block solved
// against the identity), kept for before/after ratios within one benchmark run
// (BM_AssembleLegacy). Same outputs as the solver's assemble (rows, F_a, c/R*, incidence, rhs,
// inverted blocks) up to round-off.
#include <omp.h>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <vector>

#include "sinter/contact_law.hpp"
#include "sinter/neighbor_list.hpp"
#include "sinter/quasi_static.hpp"

namespace sinter::bench {

struct LegacySystem {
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

inline std::pair<long, long> legacy_chunk(long n, int tid, int nt) { return {n * tid / nt, n * (tid + 1) / nt}; }

inline Eigen::Matrix3d legacy_cross(const Vec3& n) {
  Eigen::Matrix3d m;
  m << 0, -n.z(), n.y(), n.z(), 0, -n.x(), -n.y(), n.x(), 0;
  return m;
}

inline void legacy_assemble(LegacySystem& S, const std::vector<ContactGeometry>& contacts,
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
    const auto [c0, c1] = legacy_chunk(nc, tid, omp_get_num_threads());
    long o = 0;
    double es = 0;
    for (long c = c0; c < c1; ++c) {
      const ContactGeometry& g = contacts[c];
      const double ri = radius[g.i], rj = radius[g.j], rij = g.rij;
      const ContactCoefficients k = law.evaluate(ri, rj, rij, z[g.i], z[g.j]);
      const double inv = 1 / rij;
      const double ai = (rij * rij + ri * ri - rj * rj) * 0.5 * inv;
      S.rows[c] = {g.i, g.j, g.d.x() * inv, g.d.y() * inv, g.d.z() * inv, ai, rij - ai, k.eta_n, k.eta_t};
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
    const auto [i0, i1] = legacy_chunk(n, tid, omp_get_num_threads());
    for (long i = i0; i < i1; ++i) {
      Vec3 f = Vec3::Zero();
      Eigen::Matrix<double, 6, 6> B = Eigen::Matrix<double, 6, 6>::Zero();
      for (int k = S.inc_start[i]; k < S.inc_start[i + 1]; ++k) {
        const int c = S.inc[k] & 0x7fffffff;
        const bool jside = S.inc[k] < 0;
        const ContactRow& r = S.rows[c];
        const Vec3 n(r.nx, r.ny, r.nz);
        f += (jside ? S.fa[c] : -S.fa[c]) * n;
        const Eigen::Matrix3d P = n * n.transpose();
        const Eigen::Matrix3d T = Eigen::Matrix3d::Identity() - P;
        const double a = jside ? r.aj : r.ai;
        B.block<3, 3>(0, 0) += r.eta_n * P + r.eta_t * T;
        B.block<3, 3>(0, 3) += (jside ? a : -a) * r.eta_t * legacy_cross(n);
        B.block<3, 3>(3, 3) += a * a * r.eta_t * T;
      }
      S.b.segment<3>(6 * i) = -f;
      B.block<3, 3>(3, 0) = B.block<3, 3>(0, 3).transpose();
      for (int d = 0; d < 3; ++d) B(d, d) += drag, B(d + 3, d + 3) += drag * radius[i] * radius[i];
      const Eigen::Matrix<double, 6, 1> dg = B.diagonal();
      if (!(dg.minCoeff() > 0)) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        S.pinv[i].setZero();
        continue;
      }
      const Eigen::Matrix<double, 6, 1> sc = dg.cwiseSqrt().cwiseInverse();
      const Eigen::Matrix<double, 6, 6> Bs = sc.asDiagonal() * B * sc.asDiagonal();
      Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(Bs);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-12)) {
        if (sing[tid] < 0) sing[tid] = static_cast<int>(i);
        S.pinv[i].setZero();
      } else {
        S.pinv[i] = sc.asDiagonal() * ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity()) * sc.asDiagonal();
      }
    }
    const auto [c0, c1] = legacy_chunk(nc, tid, omp_get_num_threads());
    double kd = 0, kb = 0;
    for (long c = c0; c < c1; ++c) {
      kd += S.rows[c].eta_n * S.rows[c].len() * S.rows[c].len();
      kb += S.fa[c] * S.rows[c].len();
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
