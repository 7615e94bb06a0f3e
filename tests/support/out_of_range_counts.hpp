#pragma once
// A run's out-of-range counters as one array, the total first, then the classes in
// OutOfRangeClasses::kNames order (a checkpoint and the summary carry both).
#include <algorithm>
#include <array>

#include "sinter/simulation.hpp"

namespace sinter::test {

inline std::array<long, 1 + OutOfRangeClasses::kNames.size()> total_and_classes(const Summary& s) {
  const auto c = s.out_of_range_classes.counts();
  std::array<long, 1 + OutOfRangeClasses::kNames.size()> out{s.out_of_range_classes.total()};
  std::copy(c.begin(), c.end(), out.begin() + 1);
  return out;
}

}  // namespace sinter::test
