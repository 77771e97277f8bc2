// Micro-benchmark of the contact law alone (host, one core): what a pair
// evaluation costs without memory traffic.
#include <benchmark/benchmark.h>

#include "kernels/contact/contact_law.hpp"

static void BM_HertzMindlinContact(benchmark::State& state) {
  shoal::contact::PairLaw law;
  law.effective_modulus = 5.4e6;
  law.effective_shear = 2.2e6;
  law.damping_gamma = 1.2;
  law.friction = 0.5;
  law.finalize();
  shoal::Vec3 xi{1e-7, 0, 0};
  double delta = 1e-6;
  for (auto _ : state) {
    auto c = shoal::contact::evaluate_contact(law, delta, 2.5e-4, 6.5e-7, shoal::Vec3{0, 1, 0},
                                              shoal::Vec3{1e-3, -1e-3, 2e-4}, shoal::Vec3{}, xi, 2e-6);
    benchmark::DoNotOptimize(c);
    delta = delta < 2e-6 ? delta * 1.000001 : 1e-6;
  }
}
BENCHMARK(BM_HertzMindlinContact);

int main(int argc, char** argv) {
  Kokkos::ScopeGuard guard(argc, argv);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
