#pragma once
// The operations the contact law's templates (tables.hpp, contact_law.hpp) use beyond + - * /
// and comparisons, here for plain doubles. solver/src/lanes.hpp gives the same names for 4 and 8
// doubles (AVX2, AVX-512), one instruction each, so one template is the scalar law and the
// vector kernels. A mask is what a comparison returns: bool here.
//
// mul_add and neg_mul_add are one fused instruction in lanes; for doubles they are written as
// products and sums, so the baseline build rounds each, and an FMA build contracts them as it
// did before they existed (the same expressions).

namespace sinter {

inline double mul_add(double a, double b, double c) { return a * b + c; }      // a b + c
inline double neg_mul_add(double a, double b, double c) { return c - a * b; }  // c - a b
// maxpd / minpd order: the second operand when unordered (NaN), as the lanes do.
inline double lane_max(double a, double b) { return a > b ? a : b; }
inline double lane_min(double a, double b) { return a < b ? a : b; }
// x clamped to [0, 1] (0 for NaN, by lane_max's order); for doubles and lanes alike.
template <class T>
T clamp01(T x) {
  return lane_min(lane_max(x, T(0.0)), T(1.0));
}
inline bool mask_and(bool a, bool b) { return a && b; }
inline bool mask_or(bool a, bool b) { return a || b; }
inline bool and_not(bool a, bool b) { return !a && b; }  // (not a) and b
inline long mask_count(bool m) { return m; }
// Of two values, the second where m holds.
template <class V>
const V& pick(const V (&v)[2], bool m) {
  return v[m];
}

}  // namespace sinter
