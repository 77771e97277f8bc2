// The memory-bandwidth bound of a backend: a STREAM-like triad a(i) = b(i) + s c(i) over Kokkos
// Views in the default execution space's memory (24 bytes per element: two reads, one write;
// no write-allocate counted, as STREAM reports it). What a DEM pass's byte count is divided by
// to give its fraction of the hardware limit (docs/performance.md).
//
//   build/perf/stream_triad [elements, default 2^25] [repeats, default 20]
//
// One CSV line per run on stdout: backend, threads, elements, best and median GB/s.
#include <Kokkos_Core.hpp>
#include <Kokkos_Timer.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <vector>

int main(int argc, char** argv) {
  Kokkos::ScopeGuard guard(argc, argv);
  const long n = argc > 1 ? std::atol(argv[1]) : (1L << 25);
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 20;
  using Space = Kokkos::DefaultExecutionSpace;
  Kokkos::View<double*, Space::memory_space> a("a", n), b("b", n), c("c", n);
  Kokkos::parallel_for(
      "stream::init", Kokkos::RangePolicy<Space>(0, n), KOKKOS_LAMBDA(long i) {
        a(i) = 0.0;
        b(i) = 1.0 + 1e-9 * double(i % 1000);
        c(i) = 2.0;
      });
  Kokkos::fence();
  const double s = 3.0;
  std::vector<double> rates;
  for (int r = 0; r <= repeats; ++r) {
    Kokkos::Timer t;
    Kokkos::parallel_for(
        "stream::triad", Kokkos::RangePolicy<Space>(0, n), KOKKOS_LAMBDA(long i) { a(i) = b(i) + s * c(i); });
    Kokkos::fence();
    const double seconds = t.seconds();
    if (r > 0) rates.push_back(24.0 * double(n) / seconds / 1e9);  // the first run warms up
  }
  // A check that the triad ran: a = b + 3 c everywhere.
  double wrong = 0;
  Kokkos::parallel_reduce(
      "stream::check", Kokkos::RangePolicy<Space>(0, n),
      KOKKOS_LAMBDA(long i, double& w) { w += (a(i) == b(i) + s * c(i)) ? 0.0 : 1.0; }, wrong);
  if (wrong > 0) {
    std::fprintf(stderr, "stream_triad: %g wrong elements\n", wrong);
    return 1;
  }
  std::sort(rates.begin(), rates.end());
  std::printf("backend,threads,elements,best_GB_per_s,median_GB_per_s\n%s,%d,%ld,%.2f,%.2f\n", Space::name(),
              Space().concurrency(), n, rates.back(), rates[rates.size() / 2]);
  return 0;
}
