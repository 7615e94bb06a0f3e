#include "law_pass.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace sinter::detail {
namespace {

// The row of one contact from its geometry and coefficients (the vector kernels store the same
// fields lane by lane).
inline ContactRow make_row(const ContactGeometry& g, double inv, double ai, double eta_n, double eta_t) {
  return {g.i, g.j, g.d.x() * inv, g.d.y() * inv, g.d.z() * inv, ai, g.rij - ai, eta_n, eta_t};
}

// One contact at a time, the law evaluated as ContactLaw defines it. A thread-private law and
// restrict pointers: no store to a row can change an input, so the law's constants and the
// arrays' addresses stay in registers.
[[gnu::always_inline]] inline LawSums scalar_body(const LawPassIn& in, const LawPassOut& out, long c0,
                                                  long c1) {
  const ContactLaw law = *in.law;
  const ContactGeometry* __restrict geo = in.geo;
  const double* __restrict rad = in.radius;
  const int* __restrict zi = in.z;
  const std::array<double, 2>* __restrict zw = in.zw;
  ContactRow* __restrict row = out.row;
  double* __restrict fa = out.fa;
  double* __restrict neck = out.neck;
  LawSums s;
  for (long c = c0; c < c1; ++c) {
    const ContactGeometry& g = geo[c];
    const double ri = rad[g.i], rj = rad[g.j], rij = g.rij;
    const std::array<double, 2>& zc = zw[zi[g.i] + zi[g.j]];
    const ContactCoefficients k = law.evaluate_weighted(ri, rj, rij, zc[0], zc[1]);
    const double inv = 1 / rij;
    // Lever arm to the contact plane, clamped to [0, r_ij] (MODEL.md section 4: a sunk sphere
    // turns with its host); inactive wherever the tables apply (s >= 1.5).
    const double ai = std::min(std::max((rij * rij + ri * ri - rj * rj) * 0.5 * inv, 0.0), rij);
    row[c] = make_row(g, inv, ai, k.eta_n, k.eta_t);
    fa[c] = k.sintering_force_N;
    neck[c] = k.neck_ratio;
    s.out_of_range += k.out_of_range;
    s.eta += k.eta_n;
    s.box_diag += k.eta_n * rij * rij;  // box row: sum_c len (eta_n len) and sum_c F_a len
    s.box_rhs += k.sintering_force_N * rij;
  }
  return s;
}

LawSums scalar_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  return scalar_body(in, out, c0, c1);
}

#pragma GCC push_options
#pragma GCC target("avx2,fma")
// ---- AVX2 + FMA: four contacts per iteration, the same law (BranchView::at, evaluate_weighted)
// written in lanes. Round-off differs from the baseline (FMA, sums in four lanes), nothing else.

struct Lanes {  // one BranchView broadcast, or two blended by a mask
  __m256d lo, hi, inv_h, hold, dX0, dX1, dF0, dF1;
  __m256i cell;  // address of cell 0, per lane
};

inline Lanes broadcast(const BranchView& v) {
  return {_mm256_set1_pd(v.lo),    _mm256_set1_pd(v.hi),    _mm256_set1_pd(v.inv_h),
          _mm256_set1_pd(v.hold),  _mm256_set1_pd(v.dX[0]), _mm256_set1_pd(v.dX[1]),
          _mm256_set1_pd(v.dF[0]), _mm256_set1_pd(v.dF[1]),
          _mm256_set1_epi64x(static_cast<long long>(reinterpret_cast<std::uintptr_t>(v.cell)))};
}

inline Lanes select(const Lanes& a, const Lanes& b, __m256d use_b) {
  auto bl = [use_b](__m256d x, __m256d y) { return _mm256_blendv_pd(x, y, use_b); };
  return {bl(a.lo, b.lo),     bl(a.hi, b.hi),     bl(a.inv_h, b.inv_h), bl(a.hold, b.hold),
          bl(a.dX0, b.dX0),   bl(a.dX1, b.dX1),   bl(a.dF0, b.dF0),     bl(a.dF1, b.dF1),
          _mm256_castpd_si256(bl(_mm256_castsi256_pd(a.cell), _mm256_castsi256_pd(b.cell)))};
}

// 4x4 transpose: lane k of a, b, c, d into one vector (the 4 doubles of row k).
inline void transpose(__m256d a, __m256d b, __m256d c, __m256d d, __m256d r[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(a, b), t1 = _mm256_unpackhi_pd(a, b);
  const __m256d t2 = _mm256_unpacklo_pd(c, d), t3 = _mm256_unpackhi_pd(c, d);
  r[0] = _mm256_permute2f128_pd(t0, t2, 0x20), r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  r[2] = _mm256_permute2f128_pd(t0, t2, 0x31), r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

struct LanePoint {
  __m256d X, F, in_range;
};

// BranchView::at in lanes.
inline LanePoint read(const Lanes& v, __m256d s) {
  const __m256d se = _mm256_max_pd(s, v.hold);  // NaN s: hold (the second operand)
  const __m256d sc = _mm256_min_pd(_mm256_max_pd(se, v.lo), v.hi);
  const __m256d e = _mm256_sub_pd(se, sc);
  const __m256d u = _mm256_mul_pd(_mm256_sub_pd(sc, v.lo), v.inv_h);
  const __m128i k = _mm256_cvttpd_epi32(u);
  const __m256d t = _mm256_sub_pd(u, _mm256_cvtepi32_pd(k));
  const __m256i addr = _mm256_add_epi64(v.cell, _mm256_slli_epi64(_mm256_cvtepi32_epi64(k), 6));
  // Each lane's cell is one aligned cache line, X[0..3] then F[0..3]: two loads per lane and a
  // transpose (gathers cost ~3x more on the machines measured).
  alignas(32) std::uint64_t a[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(a), addr);
  __m256d cx[4], cf[4];
  for (int l = 0; l < 4; ++l) {
    const double* cell = reinterpret_cast<const double*>(a[l]);
    cx[l] = _mm256_load_pd(cell), cf[l] = _mm256_load_pd(cell + 4);
  }
  __m256d xq[4], fq[4];
  transpose(cx[0], cx[1], cx[2], cx[3], xq);
  transpose(cf[0], cf[1], cf[2], cf[3], fq);
  const __m256d x0 = xq[0], x1 = xq[1], x2 = xq[2], x3 = xq[3];
  const __m256d f0 = fq[0], f1 = fq[1], f2 = fq[2], f3 = fq[3];
  const __m256d above = _mm256_cmp_pd(se, v.hi, _CMP_GT_OQ);
  const __m256d nan = _mm256_mul_pd(_mm256_setzero_pd(), s);
  __m256d X = _mm256_fmadd_pd(_mm256_fmadd_pd(_mm256_fmadd_pd(x3, t, x2), t, x1), t, x0);
  __m256d F = _mm256_fmadd_pd(_mm256_fmadd_pd(_mm256_fmadd_pd(f3, t, f2), t, f1), t, f0);
  X = _mm256_add_pd(_mm256_fmadd_pd(_mm256_blendv_pd(v.dX0, v.dX1, above), e, X), nan);
  F = _mm256_add_pd(_mm256_fmadd_pd(_mm256_blendv_pd(v.dF0, v.dF1, above), e, F), nan);
  const __m256d in = _mm256_and_pd(_mm256_cmp_pd(s, v.lo, _CMP_GE_OQ), _mm256_cmp_pd(s, v.hi, _CMP_LE_OQ));
  return {X, F, in};
}

inline double hsum(__m256d v) {
  alignas(32) double x[4];
  _mm256_store_pd(x, v);
  return (x[0] + x[1]) + (x[2] + x[3]);
}

static_assert(sizeof(ContactGeometry) == 5 * sizeof(double), "lanes read i, j, d, rij by stride 40");
static_assert(sizeof(ContactRow) == 8 * sizeof(double), "lanes write rows by stride 64");

LawSums avx2_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  const ContactLaw& law = *in.law;
  const SurfaceViews& views = law.views;
  const Lanes sc0 = broadcast(views.sc[0]), sc1 = broadcast(views.sc[1]), bcc = broadcast(views.bcc);
  const __m256d s_jump = _mm256_set1_pd(views.s_jump), one = _mm256_set1_pd(1), two = _mm256_set1_pd(2),
                half = _mm256_set1_pd(0.5), zero = _mm256_setzero_pd();
  const double k8s = kPi * law.kinetic_factor / 8;
  const __m256d k8 = _mm256_set1_pd(k8s), muk8 = _mm256_set1_pd(law.mu * k8s), mu = _mm256_set1_pd(law.mu),
                gamma = _mm256_set1_pd(law.surface_energy_J_m2);
  const bool overlap = law.size_mapping == SizeMapping::overlap;
  const bool martin = law.tangential_law == TangentialLaw::martin;
  const double* gd = reinterpret_cast<const double*>(in.geo);
  LawSums sums;
  __m256d es = zero, kd = zero, kb = zero;
  long c = c0;
  for (; c + 4 <= c1; c += 4) {
    // Per lane (d, rij) is one unaligned 32-byte load; indices and the few per-particle reads
    // are scalar loads.
    __m256d g[4];
    int i[4], j[4];
    for (int l = 0; l < 4; ++l) {
      const ContactGeometry& q = in.geo[c + l];
      g[l] = _mm256_loadu_pd(gd + 5 * (c + l) + 1);
      i[l] = q.i, j[l] = q.j;
    }
    __m256d gq[4];
    transpose(g[0], g[1], g[2], g[3], gq);
    const __m256d dx = gq[0], dy = gq[1], dz = gq[2], rij = gq[3];
    const double* rad = in.radius;
    const int* z = in.z;
    const __m256d ri = _mm256_setr_pd(rad[i[0]], rad[i[1]], rad[i[2]], rad[i[3]]);
    const __m256d rj = _mm256_setr_pd(rad[j[0]], rad[j[1]], rad[j[2]], rad[j[3]]);
    const __m256d w = _mm256_setr_pd(in.zw[z[i[0]] + z[j[0]]][1], in.zw[z[i[1]] + z[j[1]]][1],
                                     in.zw[z[i[2]] + z[j[2]]][1], in.zw[z[i[3]] + z[j[3]]][1]);
    // R*, 1/R* and s as in evaluate_weighted.
    const __m256d p = _mm256_mul_pd(_mm256_mul_pd(two, ri), rj), m = _mm256_add_pd(ri, rj);
    const __m256d d = _mm256_div_pd(one, _mm256_mul_pd(p, m));
    const __m256d rs = _mm256_mul_pd(_mm256_mul_pd(p, p), d), irs = _mm256_mul_pd(_mm256_mul_pd(m, m), d);
    const __m256d s = overlap ? _mm256_fnmadd_pd(_mm256_sub_pd(m, rij), irs, two) : _mm256_mul_pd(rij, irs);
    const LanePoint p6 = read(select(sc0, sc1, _mm256_cmp_pd(s, s_jump, _CMP_GE_OQ)), s);
    const LanePoint p8 = read(bcc, s);
    const __m256d X = _mm256_fmadd_pd(_mm256_sub_pd(p8.X, p6.X), w, p6.X);
    const __m256d F = _mm256_fmadd_pd(_mm256_sub_pd(p8.F, p6.F), w, p6.F);
    const __m256d oor = _mm256_or_pd(_mm256_andnot_pd(p6.in_range, _mm256_cmp_pd(w, one, _CMP_NEQ_UQ)),
                                     _mm256_andnot_pd(p8.in_range, _mm256_cmp_pd(w, zero, _CMP_NEQ_UQ)));
    sums.out_of_range += __builtin_popcount(_mm256_movemask_pd(oor));
    const __m256d cn = _mm256_mul_pd(X, rs), c2 = _mm256_mul_pd(cn, cn);
    const __m256d eta_n = _mm256_mul_pd(_mm256_mul_pd(c2, c2), k8);
    const __m256d eta_t = martin ? _mm256_mul_pd(_mm256_mul_pd(c2, _mm256_mul_pd(rs, rs)), muk8) : _mm256_mul_pd(mu, eta_n);
    const __m256d fa = _mm256_mul_pd(_mm256_mul_pd(gamma, rs), F);
    // The row: unit normal, a_i = (r^2 + r_i^2 - r_j^2) / 2r, a_j = r - a_i.
    const __m256d inv = _mm256_div_pd(one, rij);
    const __m256d ai = _mm256_min_pd(_mm256_max_pd(_mm256_mul_pd(
        _mm256_mul_pd(_mm256_fnmadd_pd(rj, rj, _mm256_fmadd_pd(ri, ri, _mm256_mul_pd(rij, rij))), half), inv), zero), rij);
    __m256d r1[4], r2[4];
    transpose(_mm256_mul_pd(dx, inv), _mm256_mul_pd(dy, inv), _mm256_mul_pd(dz, inv), ai, r1);
    transpose(_mm256_sub_pd(rij, ai), eta_n, eta_t, zero, r2);
    for (int l = 0; l < 4; ++l) {  // (nx, ny, nz, ai), then (aj, eta_n, eta_t): the row's last 24 bytes
      ContactRow& r = out.row[c + l];
      std::memcpy(&r.i, &in.geo[c + l].i, 2 * sizeof(int));
      _mm256_storeu_pd(&r.nx, r1[l]);
      _mm_storeu_pd(&r.aj, _mm256_castpd256_pd128(r2[l]));
      _mm_store_sd(&r.eta_t, _mm256_extractf128_pd(r2[l], 1));
    }
    _mm256_storeu_pd(out.fa + c, fa);
    _mm256_storeu_pd(out.neck + c, X);
    es = _mm256_add_pd(es, eta_n);
    kd = _mm256_fmadd_pd(_mm256_mul_pd(eta_n, rij), rij, kd);
    kb = _mm256_fmadd_pd(fa, rij, kb);
  }
  const LawSums rest = scalar_body(in, out, c, c1);
  sums.out_of_range += rest.out_of_range;
  sums.eta = hsum(es) + rest.eta;
  sums.box_diag = hsum(kd) + rest.box_diag;
  sums.box_rhs = hsum(kb) + rest.box_rhs;
  return sums;
}

#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
#pragma GCC diagnostic push
// GCC 12 flags the deliberately undefined upper half in _mm512_castpd256_pd512 (a false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
// ---- AVX-512: the AVX2 kernel at eight lanes. 32 registers (no spills) and half the
// instructions per contact; on cores that split 512-bit operations in two the arithmetic costs
// the same, the front end and the out-of-order window do not.

struct Lanes8 {
  __m512d lo, hi, inv_h, hold, dX0, dX1, dF0, dF1;
  __m512i cell;
};

inline Lanes8 broadcast8(const BranchView& v) {
  return {_mm512_set1_pd(v.lo),    _mm512_set1_pd(v.hi),    _mm512_set1_pd(v.inv_h),
          _mm512_set1_pd(v.hold),  _mm512_set1_pd(v.dX[0]), _mm512_set1_pd(v.dX[1]),
          _mm512_set1_pd(v.dF[0]), _mm512_set1_pd(v.dF[1]),
          _mm512_set1_epi64(static_cast<long long>(reinterpret_cast<std::uintptr_t>(v.cell)))};
}

inline Lanes8 select8(const Lanes8& a, const Lanes8& b, __mmask8 use_b) {
  auto bl = [use_b](__m512d x, __m512d y) { return _mm512_mask_blend_pd(use_b, x, y); };
  return {bl(a.lo, b.lo),   bl(a.hi, b.hi),   bl(a.inv_h, b.inv_h), bl(a.hold, b.hold),
          bl(a.dX0, b.dX0), bl(a.dX1, b.dX1), bl(a.dF0, b.dF0),     bl(a.dF1, b.dF1),
          _mm512_mask_blend_epi64(use_b, a.cell, b.cell)};
}

// Four 4-double records per half (p[l] = [record l | record l + 4]) to four 8-lane vectors,
// and back: the 4x4 transpose in both 256-bit halves at once (it is its own inverse).
inline void transpose8(const __m512d p[4], __m512d r[4]) {
  const __m512d t0 = _mm512_unpacklo_pd(p[0], p[1]), t1 = _mm512_unpackhi_pd(p[0], p[1]);
  const __m512d t2 = _mm512_unpacklo_pd(p[2], p[3]), t3 = _mm512_unpackhi_pd(p[2], p[3]);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  r[0] = _mm512_permutex2var_pd(t0, lo, t2), r[1] = _mm512_permutex2var_pd(t1, lo, t3);
  r[2] = _mm512_permutex2var_pd(t0, hi, t2), r[3] = _mm512_permutex2var_pd(t1, hi, t3);
}

inline __m512d pair(const double* a, const double* b) {
  return _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_loadu_pd(a)), _mm256_loadu_pd(b), 1);
}

struct LanePoint8 {
  __m512d X, F;
  __mmask8 in_range;
};

// BranchView::at in eight lanes.
inline LanePoint8 read8(const Lanes8& v, __m512d s) {
  const __m512d se = _mm512_max_pd(s, v.hold);  // NaN s: hold (the second operand)
  const __m512d sc = _mm512_min_pd(_mm512_max_pd(se, v.lo), v.hi);
  const __m512d e = _mm512_sub_pd(se, sc);
  const __m512d u = _mm512_mul_pd(_mm512_sub_pd(sc, v.lo), v.inv_h);
  const __m256i k = _mm512_cvttpd_epi32(u);
  const __m512d t = _mm512_sub_pd(u, _mm512_cvtepi32_pd(k));
  const __m512i addr = _mm512_add_epi64(v.cell, _mm512_slli_epi64(_mm512_cvtepi32_epi64(k), 6));
  alignas(64) std::uint64_t a[8];
  _mm512_store_si512(a, addr);
  const double* cell[8];
  for (int l = 0; l < 8; ++l) cell[l] = reinterpret_cast<const double*>(a[l]);
  __m512d px[4], pf[4];
  for (int l = 0; l < 4; ++l) px[l] = pair(cell[l], cell[l + 4]), pf[l] = pair(cell[l] + 4, cell[l + 4] + 4);
  __m512d x[4], f[4];
  transpose8(px, x);
  transpose8(pf, f);
  const __mmask8 above = _mm512_cmp_pd_mask(se, v.hi, _CMP_GT_OQ);
  const __m512d nan = _mm512_mul_pd(_mm512_setzero_pd(), s);
  __m512d X = _mm512_fmadd_pd(_mm512_fmadd_pd(_mm512_fmadd_pd(x[3], t, x[2]), t, x[1]), t, x[0]);
  __m512d F = _mm512_fmadd_pd(_mm512_fmadd_pd(_mm512_fmadd_pd(f[3], t, f[2]), t, f[1]), t, f[0]);
  X = _mm512_add_pd(_mm512_fmadd_pd(_mm512_mask_blend_pd(above, v.dX0, v.dX1), e, X), nan);
  F = _mm512_add_pd(_mm512_fmadd_pd(_mm512_mask_blend_pd(above, v.dF0, v.dF1), e, F), nan);
  const __mmask8 in = _mm512_cmp_pd_mask(s, v.lo, _CMP_GE_OQ) & _mm512_cmp_pd_mask(s, v.hi, _CMP_LE_OQ);
  return {X, F, in};
}

LawSums avx512_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  const ContactLaw& law = *in.law;
  const SurfaceViews& views = law.views;
  const Lanes8 sc0 = broadcast8(views.sc[0]), sc1 = broadcast8(views.sc[1]), bcc = broadcast8(views.bcc);
  const __m512d s_jump = _mm512_set1_pd(views.s_jump), one = _mm512_set1_pd(1), two = _mm512_set1_pd(2),
                half = _mm512_set1_pd(0.5), zero = _mm512_setzero_pd();
  const double k8s = kPi * law.kinetic_factor / 8;
  const __m512d k8 = _mm512_set1_pd(k8s), muk8 = _mm512_set1_pd(law.mu * k8s), mu = _mm512_set1_pd(law.mu),
                gamma = _mm512_set1_pd(law.surface_energy_J_m2);
  const bool overlap = law.size_mapping == SizeMapping::overlap;
  const bool martin = law.tangential_law == TangentialLaw::martin;
  const double* gd = reinterpret_cast<const double*>(in.geo);
  LawSums sums;
  __m512d es = zero, kd = zero, kb = zero;
  long c = c0;
  for (; c + 8 <= c1; c += 8) {
    int i[8], j[8];
    __m512d pg[4];
    for (int l = 0; l < 8; ++l) i[l] = in.geo[c + l].i, j[l] = in.geo[c + l].j;
    for (int l = 0; l < 4; ++l) pg[l] = pair(gd + 5 * (c + l) + 1, gd + 5 * (c + l + 4) + 1);
    __m512d gq[4];
    transpose8(pg, gq);
    const __m512d dx = gq[0], dy = gq[1], dz = gq[2], rij = gq[3];
    const double* rad = in.radius;
    const int* z = in.z;
    const __m512d ri = _mm512_setr_pd(rad[i[0]], rad[i[1]], rad[i[2]], rad[i[3]], rad[i[4]], rad[i[5]], rad[i[6]], rad[i[7]]);
    const __m512d rj = _mm512_setr_pd(rad[j[0]], rad[j[1]], rad[j[2]], rad[j[3]], rad[j[4]], rad[j[5]], rad[j[6]], rad[j[7]]);
    double wl[8];
    for (int l = 0; l < 8; ++l) wl[l] = in.zw[z[i[l]] + z[j[l]]][1];
    const __m512d w = _mm512_loadu_pd(wl);
    // R*, 1/R* and s as in evaluate_weighted.
    const __m512d p = _mm512_mul_pd(_mm512_mul_pd(two, ri), rj), m = _mm512_add_pd(ri, rj);
    const __m512d d = _mm512_div_pd(one, _mm512_mul_pd(p, m));
    const __m512d rs = _mm512_mul_pd(_mm512_mul_pd(p, p), d), irs = _mm512_mul_pd(_mm512_mul_pd(m, m), d);
    const __m512d s = overlap ? _mm512_fnmadd_pd(_mm512_sub_pd(m, rij), irs, two) : _mm512_mul_pd(rij, irs);
    const LanePoint8 p6 = read8(select8(sc0, sc1, _mm512_cmp_pd_mask(s, s_jump, _CMP_GE_OQ)), s);
    const LanePoint8 p8 = read8(bcc, s);
    const __m512d X = _mm512_fmadd_pd(_mm512_sub_pd(p8.X, p6.X), w, p6.X);
    const __m512d F = _mm512_fmadd_pd(_mm512_sub_pd(p8.F, p6.F), w, p6.F);
    const __mmask8 oor = (~p6.in_range & _mm512_cmp_pd_mask(w, one, _CMP_NEQ_UQ)) |
                         (~p8.in_range & _mm512_cmp_pd_mask(w, zero, _CMP_NEQ_UQ));
    sums.out_of_range += __builtin_popcount(oor);
    const __m512d cn = _mm512_mul_pd(X, rs), c2 = _mm512_mul_pd(cn, cn);
    const __m512d eta_n = _mm512_mul_pd(_mm512_mul_pd(c2, c2), k8);
    const __m512d eta_t = martin ? _mm512_mul_pd(_mm512_mul_pd(c2, _mm512_mul_pd(rs, rs)), muk8) : _mm512_mul_pd(mu, eta_n);
    const __m512d fa = _mm512_mul_pd(_mm512_mul_pd(gamma, rs), F);
    // The row: unit normal, a_i = (r^2 + r_i^2 - r_j^2) / 2r, a_j = r - a_i.
    const __m512d inv = _mm512_div_pd(one, rij);
    const __m512d ai = _mm512_min_pd(_mm512_max_pd(_mm512_mul_pd(
        _mm512_mul_pd(_mm512_fnmadd_pd(rj, rj, _mm512_fmadd_pd(ri, ri, _mm512_mul_pd(rij, rij))), half), inv), zero), rij);
    const __m512d q1[4] = {_mm512_mul_pd(dx, inv), _mm512_mul_pd(dy, inv), _mm512_mul_pd(dz, inv), ai};
    const __m512d q2[4] = {_mm512_sub_pd(rij, ai), eta_n, eta_t, zero};
    __m512d r1[4], r2[4];
    transpose8(q1, r1);
    transpose8(q2, r2);
    for (int l = 0; l < 4; ++l) {  // (nx, ny, nz, ai), then (aj, eta_n, eta_t): the row's last 24 bytes
      ContactRow &ra = out.row[c + l], &rb = out.row[c + l + 4];
      std::memcpy(&ra.i, &in.geo[c + l].i, 2 * sizeof(int));
      std::memcpy(&rb.i, &in.geo[c + l + 4].i, 2 * sizeof(int));
      const __m256d a1 = _mm512_castpd512_pd256(r1[l]), b1 = _mm512_extractf64x4_pd(r1[l], 1);
      const __m256d a2 = _mm512_castpd512_pd256(r2[l]), b2 = _mm512_extractf64x4_pd(r2[l], 1);
      _mm256_storeu_pd(&ra.nx, a1);
      _mm256_storeu_pd(&rb.nx, b1);
      _mm_storeu_pd(&ra.aj, _mm256_castpd256_pd128(a2));
      _mm_store_sd(&ra.eta_t, _mm256_extractf128_pd(a2, 1));
      _mm_storeu_pd(&rb.aj, _mm256_castpd256_pd128(b2));
      _mm_store_sd(&rb.eta_t, _mm256_extractf128_pd(b2, 1));
    }
    _mm512_storeu_pd(out.fa + c, fa);
    _mm512_storeu_pd(out.neck + c, X);
    es = _mm512_add_pd(es, eta_n);
    kd = _mm512_fmadd_pd(_mm512_mul_pd(eta_n, rij), rij, kd);
    kb = _mm512_fmadd_pd(fa, rij, kb);
  }
  auto hsum8 = [](__m512d v) {
    alignas(64) double x[8];
    _mm512_store_pd(x, v);
    return ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + (x[6] + x[7]));
  };
  const LawSums rest = scalar_body(in, out, c, c1);
  sums.out_of_range += rest.out_of_range;
  sums.eta = hsum8(es) + rest.eta;
  sums.box_diag = hsum8(kd) + rest.box_diag;
  sums.box_rhs = hsum8(kb) + rest.box_rhs;
  return sums;
}

#pragma GCC diagnostic pop
#pragma GCC pop_options

}  // namespace

bool cpu_has_avx2() {
  static const bool yes = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return yes;
}

bool cpu_has_avx512() {
  static const bool yes = cpu_has_avx2() && __builtin_cpu_supports("avx512f");
  return yes;
}

LawSums law_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1, LawKernel kernel) {
  if (kernel == LawKernel::automatic)
    kernel = cpu_has_avx512() ? LawKernel::avx512 : cpu_has_avx2() ? LawKernel::avx2 : LawKernel::baseline;
  switch (kernel) {
    case LawKernel::avx512: return avx512_pass(in, out, c0, c1);
    case LawKernel::avx2: return avx2_pass(in, out, c0, c1);
    default: return scalar_pass(in, out, c0, c1);
  }
}

}  // namespace sinter::detail
