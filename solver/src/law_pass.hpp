#pragma once
// The law pass of the quasi-static assembly (internal to the solver): per contact the law, its
// row, F_a and c/R*, and the sums the box row and the drag need.
#include <array>

#include "sinter/quasi_static.hpp"

namespace sinter::detail {

struct LawSums {
  long out_of_range = 0;
  OutOfRangeClasses out_of_range_classes;  // of out_of_range
  double eta = 0, box_diag = 0, box_rhs = 0;  // sum eta_n, sum eta_n len^2, sum F_a len
};

struct LawPassIn {
  const ContactGeometry* geo;
  const double* radius;
  const int* z;
  const std::array<double, 2>* zw;  // (Z, blend weight) by z_i + z_j
  const ContactLaw* law;
};

struct LawPassOut {
  ContactRow* row;
  double* fa;
  double* neck;
};

bool cpu_has_avx2();    // and FMA
bool cpu_has_avx512();  // AVX-512F, AVX2 and FMA

// Contacts [c0, c1) with the given kernel (automatic: the widest the CPU has; the caller
// refuses a kernel the CPU lacks).
LawSums law_pass(const LawPassIn& in, const LawPassOut& out, long c0, long c1, LawKernel kernel);

}  // namespace sinter::detail
