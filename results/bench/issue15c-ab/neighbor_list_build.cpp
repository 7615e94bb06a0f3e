// The solver's Verlet-list build (NeighborList::build) timed on a random log-normal packing:
// N particles, sigma_ln 0.3, density 0.55, eta 1.008, skin 5 % of the largest radius, 1 thread;
// prints the minimum and the median of R builds (ms) and a hash of the pairs.
// Built against a tree SRC (old: main 4c3ce46, without neighbor_search.cpp; new: this branch):
//   g++ -O3 -DNDEBUG -std=gnu++20 -fopenmp -I SRC/solver/include -isystem /usr/include/eigen3 \
//       neighbor_list_build.cpp SRC/solver/src/{neighbor_list,cell_list,neighbor_search}.cpp -o nl
//   ./nl 50000 15
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "sinter/neighbor_list.hpp"

int main(int argc, char** argv) {
  const int n = argc > 1 ? std::atoi(argv[1]) : 50000, reps = argc > 2 ? std::atoi(argv[2]) : 15;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<double> r(n);
  double vol = 0;
  for (auto& ri : r) {
    ri = 75e-9 * std::exp(0.3 * std::clamp(g(rng), -3.0, 3.0));
    vol += 4.18879 * ri * ri * ri;
  }
  const double box = std::cbrt(vol / 0.55);
  std::vector<sinter::Vec3> x(n);
  for (auto& p : x) p = sinter::Vec3(u(rng), u(rng), u(rng)) * box;
  const double skin = 0.05 * *std::max_element(r.begin(), r.end());
  sinter::NeighborList list;
  std::vector<double> ms;
  for (int k = 0; k < reps; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    list.build(x, r, box, 1.008, skin, 1);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  unsigned long h = 1469598103934665603ul;
  for (const auto& [i, j] : list.pairs()) h = (h ^ (static_cast<unsigned long>(i) * 1000003u + j)) * 1099511628211ul;
  std::sort(ms.begin(), ms.end());
  std::printf("pairs %zu hash %016lx min %.3f ms median %.3f ms\n", list.pairs().size(), h, ms[0], ms[ms.size() / 2]);
}
