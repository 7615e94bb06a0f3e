// Speed benchmarks of the quasi-static solver (issue 2, "Speed"); numbers in docs/benchmarks.md.
//
//   BM_Assemble   QuasiStaticSystem::assemble (law + rows + incidence + rhs + preconditioner)
//   BM_Stage      one stage of assemble: 1 law pass, 2 incidence + rhs, 3 preconditioner
//   BM_AssembleLegacy  the previous assemble (6x6 LDLT), for before/after in one run
//   BM_Apply      one CG iteration's operator work: apply (K q) + precondition
//   BM_Solve      solve() to 1e-8, cold (q = 0) or warm (the previous step's solution)
//   BM_Step       Simulation::step() on the same packings
//
// Counters ending in _per_contact / _per_particle / _per_cg_iter are seconds per item (Google
// Benchmark prints them with SI prefixes: "18.3n" is 18.3 ns).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "packings.hpp"
#include "proto_assemble.hpp"
#include "sinter/simulation.hpp"
#include "sinter/temperature.hpp"

namespace {
using namespace sinter;
using namespace sinter::bench;

const auto kPerItem = benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert;

// kind: 0 fcc with jitter, 1 generated mono-sized, 2 generated log-normal (packings.hpp).
FixtureSpec spec_of(int cells, int z, int order, int kind) {
  FixtureSpec f;
  f.kind = static_cast<Kind>(kind);
  f.cells = cells;
  f.target_z = z;
  f.order = order ? Order::shuffled : Order::sorted;
  return f;
}

const Fixture& fixture(int cells, int z, int order, int kind = 0) {
  static std::map<std::tuple<int, int, int, int>, std::unique_ptr<Fixture>> cache;
  auto& slot = cache[{cells, z, order, kind}];
  if (!slot) slot = std::make_unique<Fixture>(make_fixture(spec_of(cells, z, order, kind)));
  return *slot;
}

void label(benchmark::State& st, const Fixture& fx) {
  st.counters["N"] = static_cast<double>(fx.config.size());
  st.counters["Z"] = fx.contacts.mean_z;
  st.counters["contacts"] = static_cast<double>(fx.contacts.list.size());
}

// Args: cells per side, target Z, threads, order (0 sorted, 1 shuffled), pc (0 block-Jacobi,
// 1 Jacobi), kind (0 fcc, 1 generated, 2 generated log-normal)
void BM_Assemble(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), st.range(3), st.range(5));
  const int threads = st.range(2);
  const Preconditioner pc = st.range(4) ? Preconditioner::jacobi : Preconditioner::block_jacobi;
  QuasiStaticSystem sys;
  assemble(sys, fx, pc, threads);  // first touch of the buffers outside the timing
  for (auto _ : st) {
    assemble(sys, fx, pc, threads);
    benchmark::DoNotOptimize(sys.rhs().data());
  }
  label(st, fx);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
  st.counters["out_of_range"] = static_cast<double>(sys.out_of_range);
}

// Args as BM_Assemble (pc ignored). The previous solver assemble (proto_assemble.hpp, LDLT of
// the 6x6 blocks), for before/after in one run; its preconditioner and rhs are compared with the
// solver's once (rel_diff_pc, rel_diff_rhs: relative 2-norm differences).
void BM_AssembleLegacy(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), st.range(3), st.range(5));
  const int threads = st.range(2);
  const SimulationParams p;
  LegacySystem ps;
  auto run = [&] {
    legacy_assemble(ps, fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, fx.volume,
                    p.applied_pressure_Pa, p.quasi_static.background_drag, threads);
  };
  run();
  for (auto _ : st) {
    run();
    benchmark::DoNotOptimize(ps.b.data());
  }
  QuasiStaticSystem sys;
  assemble(sys, fx, Preconditioner::block_jacobi, 1);
  const Eigen::VectorXd r = Eigen::VectorXd::Random(sys.dofs());
  Eigen::VectorXd z0(sys.dofs()), z1(sys.dofs());
  sys.precondition(r.data(), z0.data());
  for (int i = 0; i < ps.n; ++i) z1.segment<6>(6 * i) = ps.pinv[i] * r.segment<6>(6 * i);
  z1.tail(1) = z0.tail(1);  // box row: unchanged
  label(st, fx);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
  st.counters["rel_diff_pc"] = (z1 - z0).norm() / z0.norm();
  st.counters["rel_diff_rhs"] = (ps.b - sys.rhs()).norm() / sys.rhs().norm();
  st.counters["singular"] = ps.singular_particle;
}

// Args: cells, Z, kernel (0 baseline x86-64, 1 AVX2+FMA, 2 AVX-512), kind. The law pass (stage
// 1, one thread) with each of its kernels, for the before/after of the vector kernels in one run.
void BM_LawKernel(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), 0, st.range(3));
  const LawKernel kernels[] = {LawKernel::baseline, LawKernel::avx2, LawKernel::avx512};
  const bool has = st.range(2) == 0 || (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                                        (st.range(2) == 1 || __builtin_cpu_supports("avx512f")));
  if (!has) {
    st.SkipWithError("this CPU lacks the kernel's instructions");
    return;
  }
  QuasiStaticSystem sys;
  sys.law_kernel = kernels[st.range(2)];
  const double drag = SimulationParams{}.quasi_static.background_drag;
  for (auto _ : st) {
    sys.assemble_law(fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, drag, 1);
    benchmark::DoNotOptimize(sys.rows().data());
    benchmark::ClobberMemory();
  }
  label(st, fx);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
}

// Args: cells, Z, threads, order, stage, kind. One stage of QuasiStaticSystem::assemble on an
// assembled system: 1 law pass (rows, F_a, c/R*), 2 incidence lists + rhs, 3 block-Jacobi
// preconditioner (block sums + 6x6 inverses). 1 + 2 is the law+assembly loop of a matrix-free
// operator (the 20 ns floor); 3 is the extra of the block-Jacobi preconditioner.
void BM_Stage(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), st.range(3), st.range(5));
  const int threads = st.range(2), stage = st.range(4);
  const SimulationParams p;
  const double drag = p.quasi_static.background_drag;
  QuasiStaticSystem sys;
  assemble(sys, fx, Preconditioner::block_jacobi, threads);
  for (auto _ : st) {
    if (stage == 1) sys.assemble_law(fx.contacts.list, fx.config.radius_m, fx.contacts.z, fx.law, drag, threads);
    if (stage == 2) sys.assemble_incidence_rhs(fx.config.radius_m, fx.volume, p.applied_pressure_Pa, drag);
    if (stage == 3) sys.assemble_preconditioner(Preconditioner::block_jacobi);
    benchmark::DoNotOptimize(sys.rhs().data());
    benchmark::ClobberMemory();
  }
  label(st, fx);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
  st.counters["s_per_particle"] = benchmark::Counter(fx.config.size(), kPerItem);
}

// Args: cells, Z, threads, order, pc. One apply + one precondition = the operator work of one
// CG iteration (Eigen's CG adds 2 dot products, 3 axpys and vector copies on top).
void BM_Apply(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), st.range(3), st.range(5));
  const Preconditioner pc = st.range(4) ? Preconditioner::jacobi : Preconditioner::block_jacobi;
  QuasiStaticSystem sys;
  assemble(sys, fx, pc, st.range(2));
  Eigen::VectorXd q = Eigen::VectorXd::Random(sys.dofs()), y(sys.dofs()), zv(sys.dofs());
  for (auto _ : st) {
    sys.apply(q.data(), y.data());
    sys.precondition(y.data(), zv.data());
    benchmark::DoNotOptimize(zv.data());
  }
  label(st, fx);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
  st.counters["s_per_particle"] = benchmark::Counter(fx.config.size(), kPerItem);
}

SimulationParams sim_params(int threads) {
  SimulationParams p;
  p.threads = threads;
  p.stop.density = 0;      // off: the benchmark decides how many steps
  p.stop.steps = 1000000;
  return p;
}

// A state for the solve benchmarks: the system of one Simulation step, assembled here with
// either preconditioner, plus the Simulation's solution of the step before (the warm start).
struct SolveState {
  Fixture fx;                 // contacts, law at this step
  Eigen::VectorXd q_prev;     // previous step's solution, same particle order
  double eta_spread = 0;      // max / min eta_n over contacts
  double eta_p99_p1 = 0;      // 99th / 1st percentile of eta_n
  double density = 0;
  long steps_before = 0;
  double kinetic_ratio = 1;   // kT/(Omega dDb) of the previous step over this one's
  bool same_order = false;    // the Simulation kept the fixture's particle order
};

SolveState make_solve_state(int z, int steps_before, int kind) {
  SolveState s;
  const Fixture& green = fixture(14, z, 0, kind);
  Simulation sim(green.config, sim_params(1));
  for (int k = 0; k < steps_before; ++k) sim.step();
  const double T_prev = sim.current_sample().temperature_K;
  sim.step();  // a previous solution to warm from
  s.q_prev = sim.last_solution();
  const Sample smp = sim.current_sample();
  s.fx.config = sim.configuration();
  s.fx.contacts = find_contacts(s.fx.config, FixtureSpec{}.eta);
  s.fx.law = default_law(s.fx.contacts.mean_z, smp.temperature_K);
  s.kinetic_ratio = default_law(s.fx.contacts.mean_z, T_prev).kinetic_factor / s.fx.law.kinetic_factor;
  s.fx.volume = std::pow(s.fx.config.box_m, 3);
  s.density = s.fx.config.density();
  s.steps_before = steps_before + 1;
  // The Simulation's next step assembles exactly this system: check it saw the same contacts.
  sim.step();
  const auto& rows = sim.last_system().rows();
  s.same_order = rows.size() == s.fx.contacts.list.size();
  for (std::size_t c = 0; s.same_order && c < rows.size(); ++c)
    s.same_order = rows[c].i == s.fx.contacts.list[c].i && rows[c].j == s.fx.contacts.list[c].j;
  if (!s.same_order) std::fprintf(stderr, "warning: Simulation reordered particles; warm start invalid\n");
  QuasiStaticSystem sys;
  assemble(sys, s.fx, Preconditioner::block_jacobi, 1);
  std::vector<double> eta;
  for (const auto& r : sys.rows()) eta.push_back(r.eta_n);
  std::sort(eta.begin(), eta.end());
  s.eta_spread = eta.back() / eta.front();
  s.eta_p99_p1 = eta[eta.size() * 99 / 100] / eta[eta.size() / 100];
  return s;
}

const SolveState& solve_state(int z, int steps_before, int kind) {
  static std::map<std::tuple<int, int, int>, std::unique_ptr<SolveState>> cache;
  auto& slot = cache[{z, steps_before, kind}];
  if (!slot) slot = std::make_unique<SolveState>(make_solve_state(z, steps_before, kind));
  return *slot;
}

// Args: Z, pc (0 block-Jacobi, 1 Jacobi), start, Simulation steps before (0: green), kind.
// Start: 0 cold (q = 0); 1 warm (the previous step's solution, as Simulation does); 2 warm scaled
// by the ratio of kinetic factors (all viscosities scale with it, so velocities inversely);
// 3 warm scaled by alpha = q.b / q.Kq (the best multiple of q in the energy norm; one extra
// apply, timed). Always 10k particles (14 fcc cells or the generated 10976).
void BM_Solve(benchmark::State& st) {
  const SolveState& s = solve_state(st.range(0), st.range(3), st.range(4));
  const Preconditioner pc = st.range(1) ? Preconditioner::jacobi : Preconditioner::block_jacobi;
  const int start = st.range(2);
  QuasiStaticSystem sys;
  assemble(sys, s.fx, pc, 1);
  Eigen::VectorXd kq(sys.dofs());
  auto guess = [&] {
    if (start == 0) return Eigen::VectorXd::Zero(sys.dofs()).eval();
    Eigen::VectorXd q = s.q_prev;
    if (start == 2) q *= s.kinetic_ratio;
    if (start == 3) {
      sys.apply(q.data(), kq.data());
      const double qkq = q.dot(kq);
      if (qkq > 0) q *= q.dot(sys.rhs()) / qkq;
    }
    return q;
  };
  const double tol = SimulationParams{}.quasi_static.cg_tolerance;
  SolveReport rep;
  {  // relative residual of the starting guess (what CG has to reduce to 1e-8)
    const Eigen::VectorXd q0 = guess();
    sys.apply(q0.data(), kq.data());
    st.counters["r0"] = (sys.rhs() - kq).norm() / sys.rhs().norm();
  }
  for (auto _ : st) {
    Eigen::VectorXd q = guess();
    rep = solve(sys, q, tol, 20000);
    benchmark::DoNotOptimize(q.data());
  }
  label(st, s.fx);
  st.counters["cg_iters"] = rep.iterations;
  st.counters["residual"] = rep.residual;
  st.counters["s_per_cg_iter"] = benchmark::Counter(std::max(1, rep.iterations), kPerItem);
  st.counters["eta_max_min"] = s.eta_spread;
  st.counters["eta_p99_p1"] = s.eta_p99_p1;
  st.counters["density"] = s.density;
  st.counters["same_order"] = s.same_order;
  st.counters["kinetic_ratio"] = s.kinetic_ratio;
  if (!rep.converged) st.SetLabel("not converged");
}

// Eigen's preconditioned CG loop (ConjugateGradient.h, same stopping test |r|^2 < tol^2 |b|^2),
// written on raw buffers: no per-iteration allocation or copy of the operand, unlike the Eigen
// glue in quasi_static.cpp (KOperator copies q, SystemPreconditioner copies r). Prototype.
int proto_pcg(const QuasiStaticSystem& sys, Eigen::VectorXd& x, double tol, int max_it) {
  const Eigen::Index n = sys.dofs();
  const Eigen::VectorXd& b = sys.rhs();
  Eigen::VectorXd r(n), z(n), p(n), t(n);
  sys.apply(x.data(), t.data());
  r = b - t;
  const double rhs2 = b.squaredNorm(), thr = tol * tol * rhs2;
  if (r.squaredNorm() < thr) return 0;
  sys.precondition(r.data(), p.data());
  double abs_new = r.dot(p);
  int it = 0;
  while (it < max_it) {
    sys.apply(p.data(), t.data());
    const double alpha = abs_new / p.dot(t);
    x += alpha * p;
    r -= alpha * t;
    ++it;
    if (r.squaredNorm() < thr) break;
    sys.precondition(r.data(), z.data());
    const double abs_old = abs_new;
    abs_new = r.dot(z);
    p = z + (abs_new / abs_old) * p;
  }
  return it;
}

// Args as BM_Solve: the prototype CG loop (cold start only; iterations must equal BM_Solve's).
void BM_SolveProto(benchmark::State& st) {
  const SolveState& s = solve_state(st.range(0), st.range(3), st.range(4));
  const Preconditioner pc = st.range(1) ? Preconditioner::jacobi : Preconditioner::block_jacobi;
  QuasiStaticSystem sys;
  assemble(sys, s.fx, pc, 1);
  int iters = 0;
  for (auto _ : st) {
    Eigen::VectorXd q = Eigen::VectorXd::Zero(sys.dofs());
    iters = proto_pcg(sys, q, SimulationParams{}.quasi_static.cg_tolerance, 20000);
    benchmark::DoNotOptimize(q.data());
  }
  label(st, s.fx);
  st.counters["cg_iters"] = iters;
  st.counters["s_per_cg_iter"] = benchmark::Counter(std::max(1, iters), kPerItem);
}

// Args: cells, Z, threads, kind. Steps of one Simulation (after 2 untimed steps: list build, cold
// solve); each repetition starts a fresh Simulation, so every repetition times steps 3-5.
void BM_Step(benchmark::State& st) {
  const Fixture& fx = fixture(st.range(0), st.range(1), 0, st.range(3));
  Simulation sim(fx.config, sim_params(st.range(2)));
  sim.step();
  sim.step();
  const long it0 = sim.summary().cg_iterations_total;
  long steps = 0;
  for (auto _ : st) {
    if (!sim.step()) st.SkipWithError(sim.summary().failure_message.c_str());
    ++steps;
  }
  label(st, fx);
  st.counters["cg_iters_per_step"] = double(sim.summary().cg_iterations_total - it0) / std::max(1L, steps);
  st.counters["s_per_contact"] = benchmark::Counter(fx.contacts.list.size(), kPerItem);
  st.counters["rebuilds"] = sim.neighbor_rebuilds();
}

// 10k = 14 fcc cells (10976 particles), 50k = 23 cells (48668 particles).
// The machine is shared: single-thread cases are timed in thread CPU time (robust to other
// processes taking the core), and every case again in wall time for the 1-vs-2-thread ratio.
void OpArgs(benchmark::internal::Benchmark* b, bool wall) {
  for (int cells : {14, 23})
    for (int z : {6, 10})
      for (int threads : wall ? std::vector<int>{1, 2} : std::vector<int>{1})
        for (int order : {0, 1}) b->Args({cells, z, threads, order, 0, 0});
  for (int kind : {1, 2})  // generated packings: Z = 6 only (Z = 10 is beyond the generator)
    for (int order : {0, 1}) b->Args({14, 6, 1, order, 0, kind});
  for (int order : {0, 1}) b->Args({23, 6, 1, order, 0, 1});
  if (wall) return;
  for (int cells : {14, 23})
    for (int z : {6, 10}) b->Args({cells, z, 1, 0, 1, 0});  // Jacobi: assemble without the 6x6 LDLT
}
void OpArgsCpu(benchmark::internal::Benchmark* b) { OpArgs(b, false); }
void OpArgsWall(benchmark::internal::Benchmark* b) { OpArgs(b, true); }
void StageArgs(benchmark::internal::Benchmark* b, bool wall) {
  for (int stage : {1, 2, 3})
    for (int cells : {14, 23})
      for (int z : {6, 10})
        for (int threads : wall ? std::vector<int>{1, 2} : std::vector<int>{1})
          b->Args({cells, z, threads, 0, stage, 0});
  if (wall) return;
  for (int stage : {1, 2, 3}) b->Args({23, 6, 1, 1, stage, 0}), b->Args({23, 6, 1, 0, stage, 1});
}
void StageArgsCpu(benchmark::internal::Benchmark* b) { StageArgs(b, false); }
void StageArgsWall(benchmark::internal::Benchmark* b) { StageArgs(b, true); }
void SolveArgs(benchmark::internal::Benchmark* b) {
  const int cases[][3] = {{6, 0, 0}, {10, 0, 0}, {6, 0, 1}, {6, 0, 2}, {6, 300, 1}, {6, 300, 2}};
  for (const auto& c : cases)
    for (int pc : {0, 1})
      for (int warm : {0, 1, 2, 3}) b->Args({c[0], pc, warm, c[1], c[2]});
}
void StepArgs(benchmark::internal::Benchmark* b) {
  for (int cells : {14, 23})
    for (int z : {6, 10})
      for (int threads : {1, 2}) b->Args({cells, z, threads, 0});
  for (int cells : {14, 23})
    for (int threads : {1, 2}) b->Args({cells, 6, threads, 1});
}

const std::vector<std::string> kOpNames{"cells", "Z", "thr", "shuf", "jac", "gen"};
BENCHMARK(BM_Assemble)->Apply(OpArgsCpu)->ArgNames(kOpNames)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Assemble)->Apply(OpArgsWall)->ArgNames(kOpNames)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AssembleLegacy)->Apply(OpArgsCpu)->ArgNames(kOpNames)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_AssembleLegacy)->Apply(OpArgsWall)->ArgNames(kOpNames)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Stage)->Apply(StageArgsCpu)->ArgNames({"cells", "Z", "thr", "shuf", "stage", "gen"})
    ->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Stage)->Apply(StageArgsWall)->ArgNames({"cells", "Z", "thr", "shuf", "stage", "gen"})
    ->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LawKernel)
    ->ArgsProduct({{14, 23}, {6, 10}, {0, 1, 2}, {0}})
    ->Args({23, 6, 0, 1})->Args({23, 6, 1, 1})->Args({23, 6, 2, 1})
    ->ArgNames({"cells", "Z", "kernel", "gen"})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Apply)->Apply(OpArgsCpu)->ArgNames(kOpNames)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Apply)->Apply(OpArgsWall)->ArgNames(kOpNames)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Solve)->Apply(SolveArgs)->ArgNames({"Z", "jac", "warm", "before", "gen"})
    ->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_SolveProto)->Args({6, 0, 0, 0, 0})->Args({10, 0, 0, 0, 0})->Args({6, 0, 0, 0, 1})
    ->ArgNames({"Z", "jac", "warm", "before", "gen"})->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_Step)->Apply(StepArgs)->ArgNames({"cells", "Z", "thr", "gen"})->UseRealTime()
    ->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace

BENCHMARK_MAIN();
