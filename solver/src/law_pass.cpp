#include "law_pass.hpp"

#include <cstring>

#include "lanes.hpp"

namespace sinter::detail {
namespace {

// The law pass is written once, over the number type T of its contacts: double, one contact at
// a time, or lanes::D4 / D8, four or eight. What differs is only how a group of contacts is read
// and written (the kernels K below); the law (law_terms), the row and the sums are one template.

template <class T>
struct ContactIn {  // what the pass reads of one contact (or one per lane)
  T dx, dy, dz, rij, ri, rj, w;
};

template <class T>
struct RowOut {  // the row's fields after (i, j)
  T nx, ny, nz, ai, aj, eta_n, eta_t;
};

template <class T>
struct Sums {
  T eta, box_diag, box_rhs;
  long out_of_range;
  OutOfRangeClasses classes;
};

template <class K, class Views, class T>
[[gnu::always_inline]] inline void contact_pass(const LawPassIn& in, const LawPassOut& out, long c,
                                                const Views& views, const LawConstants<T>& k, Sums<T>& sum) {
  const ContactIn<T> g = K::load(in, c);
  const auto law = law_terms(views, k, g.ri, g.rj, g.rij, g.w);
  const T inv = T(1.0) / g.rij;
  // Lever arm to the contact plane, a_i = (r^2 + r_i^2 - r_j^2) / 2r clamped to [0, r_ij]
  // (MODEL.md section 4: a sunk sphere turns with its host); inactive wherever the tables apply
  // (s >= 1.5).
  const T ai = lane_min(lane_max(neg_mul_add(g.rj, g.rj, mul_add(g.ri, g.ri, g.rij * g.rij)) * T(0.5) * inv, T(0.0)), g.rij);
  K::store(in, out, c, {g.dx * inv, g.dy * inv, g.dz * inv, ai, g.rij - ai, law.eta_n, law.eta_t},
           law.sintering_force, law.neck_ratio);
  sum.out_of_range += mask_count(law.out_of_range);
  const auto cls = classify_out_of_range(views, law.s, g.w, law.out_of_range);
  sum.classes += {mask_count(cls.held),     mask_count(cls.no_lattice), mask_count(cls.below_sc),
                  mask_count(cls.below_bcc), mask_count(cls.above),      mask_count(cls.other)};
  sum.eta = sum.eta + law.eta_n;
  sum.box_diag = mul_add(law.eta_n * g.rij, g.rij, sum.box_diag);  // box row: sum_c len (eta_n len) and sum_c F_a len
  sum.box_rhs = mul_add(law.sintering_force, g.rij, sum.box_rhs);
}

// One contact at a time (the baseline kernel and the vector kernels' remainder).
struct Scalar {
  using T = double;
  static constexpr long width = 1;
  static SurfaceViews views(const SurfaceViews& v) { return v; }
  static LawConstants<double> constants(const LawConstants<double>& k) { return k; }
  static ContactIn<double> load(const LawPassIn& in, long c) {
    const ContactGeometry& g = in.geo[c];
    return {g.d.x(), g.d.y(), g.d.z(), g.rij, in.radius[g.i], in.radius[g.j], in.zw[in.z[g.i] + in.z[g.j]][1]};
  }
  static void store(const LawPassIn& in, const LawPassOut& out, long c, const RowOut<double>& r, double fa, double neck) {
    const ContactGeometry& g = in.geo[c];
    out.row[c] = {g.i, g.j, r.nx, r.ny, r.nz, r.ai, r.aj, r.eta_n, r.eta_t};
    out.fa[c] = fa;
    out.neck[c] = neck;
  }
};

// Contacts [c0, c1): groups of K::width, then the rest one at a time; the lanes' sums are added
// across lanes at the end. The inputs are copied to locals (a store to a row changes none of
// them), so the law's constants and the arrays' addresses stay in registers.
template <class K>
[[gnu::always_inline]] inline LawSums pass(const LawPassIn& in_arg, const LawPassOut& out_arg, long c0, long c1) {
  using T = typename K::T;
  const LawPassIn in = in_arg;
  const LawPassOut out = out_arg;
  const auto views = K::views(in.law->views);
  const LawConstants<T> k = K::constants(in.law->constants());
  Sums<T> sum{T(0.0), T(0.0), T(0.0), 0, {}};
  long c = c0;
  for (; c + K::width <= c1; c += K::width) contact_pass<K>(in, out, c, views, k, sum);
  if constexpr (K::width == 1) {
    return {sum.out_of_range, sum.classes, sum.eta, sum.box_diag, sum.box_rhs};
  } else {
    const LawSums rest = pass<Scalar>(in, out, c, c1);
    return {sum.out_of_range + rest.out_of_range, sum.classes += rest.out_of_range_classes,
            hsum(sum.eta) + rest.eta, hsum(sum.box_diag) + rest.box_diag, hsum(sum.box_rhs) + rest.box_rhs};
  }
}

LawSums scalar_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  return pass<Scalar>(in, out, c0, c1);
}

static_assert(sizeof(ContactGeometry) == 5 * sizeof(double), "lanes read i, j, d, rij by stride 40");
static_assert(sizeof(ContactRow) == 8 * sizeof(double), "lanes write rows by stride 64");

#pragma GCC push_options
#pragma GCC target("avx2,fma")
// ---- AVX2 + FMA: four contacts per group. Round-off differs from the baseline (FMA, sums in
// four lanes), nothing else.
struct Avx2 {
  using T = lanes::D4;
  static constexpr long width = 4;
  static lanes::ViewsLanes<T> views(const SurfaceViews& v) { return lanes::broadcast<T>(v); }
  static LawConstants<T> constants(const LawConstants<double>& k) { return lanes::broadcast<T>(k); }
  static ContactIn<T> load(const LawPassIn& in, long c) {
    // Per lane (d, rij) is one unaligned 32-byte load and a transpose; indices and the few
    // per-particle reads are scalar loads.
    const double* gd = reinterpret_cast<const double*>(in.geo);
    __m256d g[4];
    int i[4], j[4];
    for (int l = 0; l < 4; ++l) {
      g[l] = _mm256_loadu_pd(gd + 5 * (c + l) + 1);
      i[l] = in.geo[c + l].i, j[l] = in.geo[c + l].j;
    }
    __m256d q[4];
    lanes::transpose(g[0], g[1], g[2], g[3], q);
    const double* rad = in.radius;
    const int* z = in.z;
    return {T(q[0]), T(q[1]), T(q[2]), T(q[3]), T(_mm256_setr_pd(rad[i[0]], rad[i[1]], rad[i[2]], rad[i[3]])),
            T(_mm256_setr_pd(rad[j[0]], rad[j[1]], rad[j[2]], rad[j[3]])),
            T(_mm256_setr_pd(in.zw[z[i[0]] + z[j[0]]][1], in.zw[z[i[1]] + z[j[1]]][1], in.zw[z[i[2]] + z[j[2]]][1],
                             in.zw[z[i[3]] + z[j[3]]][1]))};
  }
  static void store(const LawPassIn& in, const LawPassOut& out, long c, const RowOut<T>& r, T fa, T neck) {
    __m256d r1[4], r2[4];
    lanes::transpose(r.nx.v, r.ny.v, r.nz.v, r.ai.v, r1);
    lanes::transpose(r.aj.v, r.eta_n.v, r.eta_t.v, _mm256_setzero_pd(), r2);
    for (int l = 0; l < 4; ++l) {  // (nx, ny, nz, ai), then (aj, eta_n, eta_t): the row's last 24 bytes
      ContactRow& w = out.row[c + l];
      std::memcpy(&w.i, &in.geo[c + l].i, 2 * sizeof(int));
      _mm256_storeu_pd(&w.nx, r1[l]);
      _mm_storeu_pd(&w.aj, _mm256_castpd256_pd128(r2[l]));
      _mm_store_sd(&w.eta_t, _mm256_extractf128_pd(r2[l], 1));
    }
    _mm256_storeu_pd(out.fa + c, fa.v);
    _mm256_storeu_pd(out.neck + c, neck.v);
  }
};

[[gnu::flatten]] LawSums avx2_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  return pass<Avx2>(in, out, c0, c1);
}
#pragma GCC pop_options

#pragma GCC push_options
#pragma GCC target("avx512f,avx2,fma")
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // lanes::pair's undefined upper half (GCC 12)
// ---- AVX-512: eight contacts per group. 32 registers (no spills) and half the instructions
// per contact; on cores that split 512-bit operations in two the arithmetic costs the same, the
// front end and the out-of-order window do not.
struct Avx512 {
  using T = lanes::D8;
  static constexpr long width = 8;
  static lanes::ViewsLanes<T> views(const SurfaceViews& v) { return lanes::broadcast<T>(v); }
  static LawConstants<T> constants(const LawConstants<double>& k) { return lanes::broadcast<T>(k); }
  static ContactIn<T> load(const LawPassIn& in, long c) {
    const double* gd = reinterpret_cast<const double*>(in.geo);
    int i[8], j[8];
    __m512d pg[4];
    for (int l = 0; l < 8; ++l) i[l] = in.geo[c + l].i, j[l] = in.geo[c + l].j;
    for (int l = 0; l < 4; ++l) pg[l] = lanes::pair(gd + 5 * (c + l) + 1, gd + 5 * (c + l + 4) + 1);
    __m512d q[4];
    lanes::transpose8(pg, q);
    const double* rad = in.radius;
    const int* z = in.z;
    double wl[8];
    for (int l = 0; l < 8; ++l) wl[l] = in.zw[z[i[l]] + z[j[l]]][1];
    return {T(q[0]), T(q[1]), T(q[2]), T(q[3]),
            T(_mm512_setr_pd(rad[i[0]], rad[i[1]], rad[i[2]], rad[i[3]], rad[i[4]], rad[i[5]], rad[i[6]], rad[i[7]])),
            T(_mm512_setr_pd(rad[j[0]], rad[j[1]], rad[j[2]], rad[j[3]], rad[j[4]], rad[j[5]], rad[j[6]], rad[j[7]])),
            T(_mm512_loadu_pd(wl))};
  }
  static void store(const LawPassIn& in, const LawPassOut& out, long c, const RowOut<T>& r, T fa, T neck) {
    const __m512d q1[4] = {r.nx.v, r.ny.v, r.nz.v, r.ai.v};
    const __m512d q2[4] = {r.aj.v, r.eta_n.v, r.eta_t.v, _mm512_setzero_pd()};
    __m512d r1[4], r2[4];
    lanes::transpose8(q1, r1);
    lanes::transpose8(q2, r2);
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
    _mm512_storeu_pd(out.fa + c, fa.v);
    _mm512_storeu_pd(out.neck + c, neck.v);
  }
};

[[gnu::flatten]] LawSums avx512_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1) {
  return pass<Avx512>(in, out, c0, c1);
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
