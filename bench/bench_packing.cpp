// Speed of the green-packing generator. The full-size paper samples (setup 1 at Z0 = 6,
// 49,000 particles; setup 3 and setup 4 at Z0 = 6, which use soft inflation / extended
// attraction) are registered too; run them alone with
//   bench_packing --benchmark_filter='Setup1'
// Counters: achieved mean Z and the seconds spent in each of the three steps (and the overlap
// removal trials of step 3), as recorded in the packing's metadata.
#include <benchmark/benchmark.h>

#include <string>

#include "sinter/packing_generator.hpp"

using namespace sinter;

namespace {

void run(benchmark::State& state, long n, double density, double z0, SizeDistribution d) {
  PackingParams p;
  p.n_particles = n;
  p.density = density;
  p.target_z = z0;
  p.distribution = d;
  p.threads = static_cast<int>(state.range(0));
  Configuration c;
  for (auto _ : state) {
    c = generate_packing(p);
    benchmark::DoNotOptimize(c.position_m.data());
  }
  state.counters["N"] = static_cast<double>(n);
  state.counters["mean_Z"] = std::stod(c.meta.at("mean_z"));
  for (const char* k : {"placement", "growth", "attraction", "removal"})
    state.counters[std::string("s_") + k] = std::stod(c.meta.at(std::string("time_s.") + k));
  state.counters["attraction_iterations"] = std::stod(c.meta.at("iterations.attraction"));
  state.counters["inflated"] = std::stod(c.meta.at("growth.inflated_to")) > 0;         // step 2b ran
  state.counters["extended_at"] = std::stod(c.meta.at("attraction.extended_at"));      // -1: not extended
}

void BM_Mono2000_Z4(benchmark::State& s) { run(s, 2000, 0.556, 4, SizeDistribution::mono); }
void BM_Mono2000_Z6(benchmark::State& s) { run(s, 2000, 0.556, 6, SizeDistribution::mono); }
void BM_Lognormal2000_Z5(benchmark::State& s) { run(s, 2000, 0.565, 5, SizeDistribution::lognormal); }
void BM_LognormalDense2000_Z4(benchmark::State& s) { run(s, 2000, 0.631, 4, SizeDistribution::lognormal); }
void BM_MonoDense2000_Z5(benchmark::State& s) { run(s, 2000, 0.630, 5, SizeDistribution::mono); }
void BM_LognormalDense2000_Z6(benchmark::State& s) { run(s, 2000, 0.631, 6, SizeDistribution::lognormal); }
void BM_Setup1_Z6(benchmark::State& s) { run(s, 49000, 0.556, 6, SizeDistribution::mono); }
void BM_Setup3_Z6(benchmark::State& s) { run(s, 56000, 0.630, 6, SizeDistribution::mono); }
void BM_Setup4_Z6(benchmark::State& s) { run(s, 38000, 0.631, 6, SizeDistribution::lognormal); }
void BM_Setup2_Z5(benchmark::State& s) { run(s, 33000, 0.565, 5, SizeDistribution::lognormal); }

void BM_CoordinationStats(benchmark::State& state) {
  PackingParams p;
  p.n_particles = 20000;
  p.density = 0.565;
  p.target_z = 4;
  p.distribution = SizeDistribution::lognormal;
  const Configuration c = generate_packing(p);
  for (auto _ : state) benchmark::DoNotOptimize(coordination_stats(c, 1.008).mean_z);
  state.SetItemsProcessed(state.iterations() * static_cast<long>(c.size()));
}

}  // namespace

BENCHMARK(BM_Mono2000_Z4)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Mono2000_Z6)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Lognormal2000_Z5)->Arg(1)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LognormalDense2000_Z4)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_MonoDense2000_Z5)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_LognormalDense2000_Z6)->Arg(1)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_CoordinationStats)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Setup1_Z6)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Setup2_Z5)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Setup3_Z6)->Arg(1)->Arg(2)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Setup4_Z6)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

BENCHMARK_MAIN();
