// Reproduces a latent bug in QuasiStaticSystem::apply (docs/benchmarks.md section 8): when OpenMP
// grants fewer threads than `threads` (nested region, OMP_DYNAMIC, OMP_THREAD_LIMIT), the box
// row sums stale per-thread partial sums. Not built by CMake (not bench_*); build by hand:
//   g++ -O2 -std=c++20 -fopenmp -Isolver/include -I/usr/include/eigen3 bench/repro_apply_nested.cpp \
//       build/h-bench/solver/libsinter_solver.a -lcrypto -o /tmp/repro && /tmp/repro
#include "packings.hpp"
#include <omp.h>
#include <cstdio>
using namespace sinter; using namespace sinter::bench;
int main() {
  FixtureSpec f; f.cells = 6; f.target_z = 6;
  Fixture fx = make_fixture(f);
  QuasiStaticSystem sys; assemble(sys, fx, Preconditioner::block_jacobi, 2);
  const Eigen::Index n = sys.dofs();
  Eigen::VectorXd q = Eigen::VectorXd::Random(n), y1(n), y0(n), y2(n);
  QuasiStaticSystem s1; assemble(s1, fx, Preconditioner::block_jacobi, 1);
  s1.apply(q.data(), y0.data());                 // reference, 1 thread
  sys.apply(q.data(), y1.data());                // 2 threads, top level
  Eigen::VectorXd q2 = 2 * q;                    // different input: stale partial sums would show
  s1.apply(q2.data(), y0.data());
#pragma omp parallel num_threads(2)
  if (omp_get_thread_num() == 0) sys.apply(q2.data(), y2.data());  // nested: inner team of 1
  printf("box row: 1-thread %.17g, nested 2-thread %.17g, rel diff %.3g; particle rows max diff %.3g\n",
         y0[n - 1], y2[n - 1], std::abs(y2[n - 1] - y0[n - 1]) / std::abs(y0[n - 1]),
         (y2.head(n - 1) - y0.head(n - 1)).cwiseAbs().maxCoeff() / y0.head(n-1).cwiseAbs().maxCoeff());
}
