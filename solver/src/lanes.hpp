#pragma once
// Lane types for the law pass (internal to the solver): 4 doubles (AVX2 + FMA) and 8 doubles
// (AVX-512), with the operations of sinter/lane_ops.hpp, one intrinsic each, so that the law's
// templates (read_branch, law_terms) instantiated on them are the vector kernels. Only
// law_pass.cpp includes this. Each type's functions are compiled for its instruction set
// (#pragma GCC target); the templates are not, so the kernels that use them are
// [[gnu::flatten]]: everything inlines into a function compiled for the instructions.
#include <immintrin.h>

#include <cstdint>

#include "sinter/contact_law.hpp"

namespace sinter::lanes {

// ---- AVX2 + FMA: four doubles.
#pragma GCC push_options
#pragma GCC target("avx2,fma")

struct M4 {  // a comparison's result: all-ones lanes where it holds
  __m256d v;
};
struct Cells4 {  // per lane, the address of a branch's cell 0
  __m256i v;
};
struct D4 {
  using Mask = M4;
  using Cells = Cells4;
  static constexpr int width = 4;
  __m256d v;
  D4() = default;
  explicit D4(__m256d x) : v(x) {}
  explicit D4(double x) : v(_mm256_set1_pd(x)) {}
  static Cells4 broadcast_cells(const SurfaceCell* cell) {
    return {_mm256_set1_epi64x(static_cast<long long>(reinterpret_cast<std::uintptr_t>(cell)))};
  }
};

inline D4 operator+(D4 a, D4 b) { return D4(_mm256_add_pd(a.v, b.v)); }
inline D4 operator-(D4 a, D4 b) { return D4(_mm256_sub_pd(a.v, b.v)); }
inline D4 operator*(D4 a, D4 b) { return D4(_mm256_mul_pd(a.v, b.v)); }
inline D4 operator/(D4 a, D4 b) { return D4(_mm256_div_pd(a.v, b.v)); }
inline M4 operator>(D4 a, D4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GT_OQ)}; }
inline M4 operator>=(D4 a, D4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_GE_OQ)}; }
inline M4 operator<=(D4 a, D4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_LE_OQ)}; }
inline M4 operator!=(D4 a, D4 b) { return {_mm256_cmp_pd(a.v, b.v, _CMP_NEQ_UQ)}; }  // true for NaN, as for doubles
inline D4 mul_add(D4 a, D4 b, D4 c) { return D4(_mm256_fmadd_pd(a.v, b.v, c.v)); }
inline D4 neg_mul_add(D4 a, D4 b, D4 c) { return D4(_mm256_fnmadd_pd(a.v, b.v, c.v)); }
inline D4 lane_max(D4 a, D4 b) { return D4(_mm256_max_pd(a.v, b.v)); }
inline D4 lane_min(D4 a, D4 b) { return D4(_mm256_min_pd(a.v, b.v)); }
inline M4 mask_and(M4 a, M4 b) { return {_mm256_and_pd(a.v, b.v)}; }
inline M4 mask_or(M4 a, M4 b) { return {_mm256_or_pd(a.v, b.v)}; }
inline M4 and_not(M4 a, M4 b) { return {_mm256_andnot_pd(a.v, b.v)}; }
inline long mask_count(M4 m) { return __builtin_popcount(_mm256_movemask_pd(m.v)); }
inline D4 select(M4 m, D4 a, D4 b) { return D4(_mm256_blendv_pd(a.v, b.v, m.v)); }  // b where m
inline Cells4 select(M4 m, Cells4 a, Cells4 b) {
  return {_mm256_castpd_si256(_mm256_blendv_pd(_mm256_castsi256_pd(a.v), _mm256_castsi256_pd(b.v), m.v))};
}

// 4x4 transpose: lane k of a, b, c, d into one vector (the 4 doubles of row k).
inline void transpose(__m256d a, __m256d b, __m256d c, __m256d d, __m256d r[4]) {
  const __m256d t0 = _mm256_unpacklo_pd(a, b), t1 = _mm256_unpackhi_pd(a, b);
  const __m256d t2 = _mm256_unpacklo_pd(c, d), t3 = _mm256_unpackhi_pd(c, d);
  r[0] = _mm256_permute2f128_pd(t0, t2, 0x20), r[1] = _mm256_permute2f128_pd(t1, t3, 0x20);
  r[2] = _mm256_permute2f128_pd(t0, t2, 0x31), r[3] = _mm256_permute2f128_pd(t1, t3, 0x31);
}

inline CellAt<D4> cell_at(Cells4 cell, D4 u) {
  const __m128i k = _mm256_cvttpd_epi32(u.v);
  const D4 t(_mm256_sub_pd(u.v, _mm256_cvtepi32_pd(k)));
  const __m256i addr = _mm256_add_epi64(cell.v, _mm256_slli_epi64(_mm256_cvtepi32_epi64(k), 6));
  // Each lane's cell is one aligned cache line, X[0..3] then F[0..3]: two loads per lane and a
  // transpose (gathers cost ~3x more on the machines measured).
  alignas(32) std::uint64_t a[4];
  _mm256_store_si256(reinterpret_cast<__m256i*>(a), addr);
  __m256d cx[4], cf[4];
  for (int l = 0; l < 4; ++l) {
    const double* c = reinterpret_cast<const double*>(a[l]);
    cx[l] = _mm256_load_pd(c), cf[l] = _mm256_load_pd(c + 4);
  }
  __m256d x[4], f[4];
  transpose(cx[0], cx[1], cx[2], cx[3], x);
  transpose(cf[0], cf[1], cf[2], cf[3], f);
  return {t, {D4(x[0]), D4(x[1]), D4(x[2]), D4(x[3])}, {D4(f[0]), D4(f[1]), D4(f[2]), D4(f[3])}};
}

inline double hsum(D4 v) {
  alignas(32) double x[4];
  _mm256_store_pd(x, v.v);
  return (x[0] + x[1]) + (x[2] + x[3]);
}

#pragma GCC pop_options

// ---- AVX-512: eight doubles.
#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
#pragma GCC diagnostic push
// GCC 12 flags the deliberately undefined upper half in _mm512_castpd256_pd512 (a false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

struct M8 {
  __mmask8 v;
};
struct Cells8 {
  __m512i v;
};
struct D8 {
  using Mask = M8;
  using Cells = Cells8;
  static constexpr int width = 8;
  __m512d v;
  D8() = default;
  explicit D8(__m512d x) : v(x) {}
  explicit D8(double x) : v(_mm512_set1_pd(x)) {}
  static Cells8 broadcast_cells(const SurfaceCell* cell) {
    return {_mm512_set1_epi64(static_cast<long long>(reinterpret_cast<std::uintptr_t>(cell)))};
  }
};

inline D8 operator+(D8 a, D8 b) { return D8(_mm512_add_pd(a.v, b.v)); }
inline D8 operator-(D8 a, D8 b) { return D8(_mm512_sub_pd(a.v, b.v)); }
inline D8 operator*(D8 a, D8 b) { return D8(_mm512_mul_pd(a.v, b.v)); }
inline D8 operator/(D8 a, D8 b) { return D8(_mm512_div_pd(a.v, b.v)); }
inline M8 operator>(D8 a, D8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GT_OQ)}; }
inline M8 operator>=(D8 a, D8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_GE_OQ)}; }
inline M8 operator<=(D8 a, D8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_LE_OQ)}; }
inline M8 operator!=(D8 a, D8 b) { return {_mm512_cmp_pd_mask(a.v, b.v, _CMP_NEQ_UQ)}; }
inline D8 mul_add(D8 a, D8 b, D8 c) { return D8(_mm512_fmadd_pd(a.v, b.v, c.v)); }
inline D8 neg_mul_add(D8 a, D8 b, D8 c) { return D8(_mm512_fnmadd_pd(a.v, b.v, c.v)); }
inline D8 lane_max(D8 a, D8 b) { return D8(_mm512_max_pd(a.v, b.v)); }
inline D8 lane_min(D8 a, D8 b) { return D8(_mm512_min_pd(a.v, b.v)); }
inline M8 mask_and(M8 a, M8 b) { return {static_cast<__mmask8>(a.v & b.v)}; }
inline M8 mask_or(M8 a, M8 b) { return {static_cast<__mmask8>(a.v | b.v)}; }
inline M8 and_not(M8 a, M8 b) { return {static_cast<__mmask8>(~a.v & b.v)}; }
inline long mask_count(M8 m) { return __builtin_popcount(m.v); }
inline D8 select(M8 m, D8 a, D8 b) { return D8(_mm512_mask_blend_pd(m.v, a.v, b.v)); }
inline Cells8 select(M8 m, Cells8 a, Cells8 b) { return {_mm512_mask_blend_epi64(m.v, a.v, b.v)}; }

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

inline CellAt<D8> cell_at(Cells8 cell, D8 u) {
  const __m256i k = _mm512_cvttpd_epi32(u.v);
  const D8 t(_mm512_sub_pd(u.v, _mm512_cvtepi32_pd(k)));
  const __m512i addr = _mm512_add_epi64(cell.v, _mm512_slli_epi64(_mm512_cvtepi32_epi64(k), 6));
  alignas(64) std::uint64_t a[8];
  _mm512_store_si512(a, addr);
  const double* c[8];
  for (int l = 0; l < 8; ++l) c[l] = reinterpret_cast<const double*>(a[l]);
  __m512d px[4], pf[4];
  for (int l = 0; l < 4; ++l) px[l] = pair(c[l], c[l + 4]), pf[l] = pair(c[l] + 4, c[l + 4] + 4);
  __m512d x[4], f[4];
  transpose8(px, x);
  transpose8(pf, f);
  return {t, {D8(x[0]), D8(x[1]), D8(x[2]), D8(x[3])}, {D8(f[0]), D8(f[1]), D8(f[2]), D8(f[3])}};
}

inline double hsum(D8 v) {
  alignas(64) double x[8];
  _mm512_store_pd(x, v.v);
  return ((x[0] + x[1]) + (x[2] + x[3])) + ((x[4] + x[5]) + (x[6] + x[7]));
}

#pragma GCC diagnostic pop
#pragma GCC pop_options

// ---- Both: a SurfaceViews and the law's constants broadcast to lanes of type D.

template <class D>
struct BranchLanes {  // BranchView in lanes
  D lo, hi, inv_h, hold, dX[2], dF[2];
  typename D::Cells cell;
};

template <class D>
struct SwitchLanes {  // BranchSwitchView in lanes
  D a, inv, b;
};

template <class D>
struct ViewsLanes {  // SurfaceViews in lanes
  BranchLanes<D> sc[2], bcc[2];
  SwitchLanes<D> sc_switch, bcc_switch;
  D open_scale;
};

template <class D>
BranchLanes<D> broadcast(const BranchView& v) {
  return {D(v.lo), D(v.hi), D(v.inv_h), D(v.hold), {D(v.dX[0]), D(v.dX[1])}, {D(v.dF[0]), D(v.dF[1])},
          D::broadcast_cells(v.cell)};
}

template <class D>
ViewsLanes<D> broadcast(const SurfaceViews& v) {
  auto sw = [](const BranchSwitchView& s) { return SwitchLanes<D>{D(s.a), D(s.inv), D(s.b)}; };
  return {{broadcast<D>(v.sc[0]), broadcast<D>(v.sc[1])}, {broadcast<D>(v.bcc[0]), broadcast<D>(v.bcc[1])},
          sw(v.sc_switch), sw(v.bcc_switch), D(v.open_scale)};
}

template <class D>
LawConstants<D> broadcast(const LawConstants<double>& k) {
  return {D(k.surface_energy), D(k.k8), D(k.mu_k8), D(k.mu), k.overlap, k.martin};
}

// Of two values (or two branches), the second in the lanes where m holds.
template <class D>
D pick(const D (&v)[2], typename D::Mask m) {
  return select(m, v[0], v[1]);
}
template <class D>
BranchLanes<D> pick(const BranchLanes<D> (&b)[2], typename D::Mask m) {
  auto s = [m](auto x, auto y) { return select(m, x, y); };
  const BranchLanes<D>&x = b[0], &y = b[1];
  return {s(x.lo, y.lo),           s(x.hi, y.hi),  s(x.inv_h, y.inv_h), s(x.hold, y.hold),
          {s(x.dX[0], y.dX[0]), s(x.dX[1], y.dX[1])}, {s(x.dF[0], y.dF[0]), s(x.dF[1], y.dF[1])},
          s(x.cell, y.cell)};
}

}  // namespace sinter::lanes
