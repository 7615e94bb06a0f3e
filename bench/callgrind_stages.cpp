// callgrind driver for the per-stage instruction counts of docs/benchmarks.md (not built by CMake).
// Build and run (from the repository root, after building sinter_solver in build/h-perf):
//   g++ -std=c++20 -O3 -DNDEBUG -g -fopenmp -Isolver/include -I/usr/include/eigen3 bench/callgrind_stages.cpp \
//       build/h-perf/solver/libsinter_solver.a -o /tmp/cg_stages
//   valgrind --tool=callgrind --callgrind-out-file=cg.out /tmp/cg_stages 10 6   # fcc, 10 cells, Z = 6
//   callgrind_annotate --inclusive=yes cg.out | grep run_   # inclusive Ir per stage, 5 calls each
#include "packings.hpp"
#include "proto_assemble.hpp"
#include <cstdio>
#include <cstdlib>
#include <cstring>
using namespace sinter; using namespace sinter::bench;
__attribute__((noinline)) void run_law(QuasiStaticSystem& s, const Fixture& fx) { s.assemble_law(fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, 1e-9, 1); }
__attribute__((noinline)) void run_inc(QuasiStaticSystem& s, const Fixture& fx) { s.assemble_incidence_rhs(fx.config.radius_m, fx.volume, 0, 1e-9); }
__attribute__((noinline)) void run_pc(QuasiStaticSystem& s) { s.assemble_preconditioner(Preconditioner::block_jacobi); }
__attribute__((noinline)) void run_legacy(LegacySystem& ps, const Fixture& fx) { legacy_assemble(ps, fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, fx.volume, 0, 1e-9, 1); }
__attribute__((noinline)) void run_apply(QuasiStaticSystem& s, Eigen::VectorXd& q, Eigen::VectorXd& y, Eigen::VectorXd& z) { s.apply(q.data(), y.data()); s.precondition(y.data(), z.data()); }
int main(int argc, char** argv) {
  FixtureSpec f; f.cells = atoi(argv[1]); f.target_z = atof(argv[2]);
  const int reps = 5;
  Fixture fx = make_fixture(f);
  QuasiStaticSystem sys; LegacySystem ps;
  assemble(sys, fx, Preconditioner::block_jacobi, 1);
  Eigen::VectorXd q = Eigen::VectorXd::Random(sys.dofs()), y(sys.dofs()), z(sys.dofs());
  for (int k = 0; k < reps; ++k) {
    run_law(sys, fx); run_inc(sys, fx); run_pc(sys); run_legacy(ps, fx); run_apply(sys, q, y, z);
  }
  printf("N=%zu contacts=%zu\n", fx.config.size(), fx.contacts.list.size());
}
