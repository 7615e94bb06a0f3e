// callgrind driver for the law pass's instruction count per kernel (docs/benchmarks.md section 16;
// not built by CMake). fcc fixture, 5 law passes; kernel 1 baseline, 2 AVX2 (valgrind 3.19 has no AVX-512):
//   g++ -std=gnu++20 -O3 -DNDEBUG -g -fopenmp -Isolver/include -Ibench -I/usr/include/suitesparse -isystem /usr/include/eigen3 \
//       bench/callgrind_law.cpp build/release/solver/libsinter_solver.a -lcholmod -lsuitesparseconfig -lcrypto -o /tmp/cg_law
//   valgrind --tool=callgrind --collect-atstart=no --toggle-collect='run_law*' /tmp/cg_law 10 6 2   # "Collected" = Ir
#include "packings.hpp"
#include <cstdio>
#include <cstdlib>
using namespace sinter; using namespace sinter::bench;
__attribute__((noinline)) void run_law(QuasiStaticSystem& s, const Fixture& fx) { s.assemble_law(fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, 1e-9, 1); }
int main(int argc, char** argv) {
  FixtureSpec f; f.cells = atoi(argv[1]); f.target_z = atof(argv[2]);
  Fixture fx = make_fixture(f);
  QuasiStaticSystem sys;
  sys.law_kernel = static_cast<LawKernel>(atoi(argv[3]));  // 1 baseline, 2 avx2, 3 avx512
  for (int k = 0; k < 5; ++k) run_law(sys, fx);
  printf("N=%zu contacts=%zu\n", fx.config.size(), fx.contacts.list.size());
}
