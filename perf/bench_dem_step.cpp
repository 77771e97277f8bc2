// DEM step throughput on the settled 10^5 bed of perf/scenes/dense_bed_1e5.toml, with the
// walls and gravity fused into the kick-drift pass (fused/1) or in a pass of their own
// (fused/0, the default). Same binary, same bed, same threads: the pair isolates the fusion.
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
  sys.fuse_walls(state.range(0) != 0);
  for (int s = 0; s < 20; ++s) sys.step();  // warm up: first build, caches
  const int steps = 20;
  for (auto _ : state) {
    for (int s = 0; s < steps; ++s) sys.step();
    Kokkos::fence();
  }
  state.counters["particle_steps_per_s"] = benchmark::Counter(
      double(state.iterations()) * steps * double(sys.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_DemStep)->ArgName("fused")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();
}  // namespace

int main(int argc, char** argv) {
  Kokkos::ScopeGuard guard(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
