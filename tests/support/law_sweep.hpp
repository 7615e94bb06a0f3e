#pragma once
// Contacts that sweep s over every piece of the tables (held below 1.5, linear below, the sc
// closed- and open-pore branches and their jump, the splines, linear above), 1203 of them so that
// a vector kernel's remainder runs too, contact 5 with NaN geometry. For the law pass's kernel
// test and bench/law_pass_hashes.cpp.
#include <cmath>
#include <random>
#include <vector>

#include "sinter/neighbor_list.hpp"

namespace sinter::test {

struct LawSweep {
  std::vector<double> radius;
  std::vector<int> z;
  std::vector<ContactGeometry> contacts;
};

inline LawSweep law_sweep() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  const int n = 400;
  LawSweep w{std::vector<double>(n), std::vector<int>(n), {}};
  for (int i = 0; i < n; ++i) w.radius[i] = 75e-9 * std::exp(0.5 * (u(rng) - 0.5)), w.z[i] = 1 + static_cast<int>(12 * u(rng));
  for (int k = 0; k < 1203; ++k) {
    const int i = static_cast<int>(n * u(rng)), j = (i + 1 + static_cast<int>((n - 1) * u(rng))) % n;
    const double rij = (w.radius[i] + w.radius[j]) * (0.3 + 0.75 * u(rng));  // s from about -0.8 to 2.1
    const double th = 2 * kPi * u(rng), ct = 2 * u(rng) - 1, st = std::sqrt(1 - ct * ct);
    w.contacts.push_back({std::min(i, j), std::max(i, j), rij * Vec3(st * std::cos(th), st * std::sin(th), ct), rij});
  }
  w.contacts[5].rij = w.contacts[5].d.x() = std::nan("");
  return w;
}

}  // namespace sinter::test
