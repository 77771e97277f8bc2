// DEM step throughput on the settled 10^5 bed of perf/scenes/dense_bed_1e5.toml under each
// force-pass strategy of DemSystem::PassStrategy: the defaults (strategy/0), the host rows one
// contact at a time instead of in lanes (1), the half list through a ScatterView instead of
// slab phases (2), every grain against every wall instead of the walls near it (3). Same
// binary, same bed, same threads: each pair with strategy/0 isolates one choice, the
// measurement behind its default (docs/performance.md).
//   OMP_NUM_THREADS=2 build/perf/bench_dem_step --benchmark_repetitions=6
//       --benchmark_enable_random_interleaving=true   (one command line)
// (run from the source tree after `bash perf/run_benchmarks.sh build 1e4`, which makes the bed).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <memory>

#include "core/scene.hpp"
#include "dem/dem_system.hpp"
#include "dem/packing.hpp"

namespace {
using System = shoal::dem::DemSystem<Kokkos::DefaultExecutionSpace>;

void BM_DemStep(benchmark::State& state) {
  const auto scene = shoal::core::load_scene("perf/scenes/dense_bed_1e5.toml");
  const auto grains = shoal::dem::make_initial_particles(scene);
  System sys(scene, grains);
  System::PassStrategy strategy;
  strategy.lanes = state.range(0) != 1;
  strategy.slab_phases = state.range(0) != 2;
  strategy.cull_walls = state.range(0) != 3;
  sys.set_strategy(strategy);
  sys.rebuild(true);  // the rows as the strategy wants them (slab phases: in cell order)
  for (int s = 0; s < 20; ++s) sys.step();  // warm up: first build, caches
  const int steps = 20;
  for (auto _ : state) {
    for (int s = 0; s < steps; ++s) sys.step();
    Kokkos::fence();
  }
  state.counters["particle_steps_per_s"] = benchmark::Counter(
      double(state.iterations()) * steps * double(sys.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DemStep)->ArgName("strategy")->DenseRange(0, 3)->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard guard(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
