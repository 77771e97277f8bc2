// perf/fluid_step: cost of one full fluid step (two momentum stages, two
// projections) on an n^3 lid-driven box (walls, lid at y = 1, Re = 100),
// after the flow has started. CSV on stdout.
//   perf_fluid_step [n ...]     default: 32 64 128
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cfd/fluid_solver.hpp"
#include "kernels/kokkos_compat.hpp"

using Space = Kokkos::DefaultExecutionSpace;

int main(int argc, char** argv) {
  shoal::initialize_kokkos(0);
  {
    std::vector<int> sizes;
    for (int a = 1; a < argc; ++a) sizes.push_back(std::atoi(argv[a]));
    if (sizes.empty()) sizes = {32, 64, 128};
    std::printf("backend,threads,n,cells,steps,step_s,pressure_iterations_per_step,cells_per_s\n");
    for (int n : sizes) {
      shoal::cfd::Grid g;
      g.n = {n, n, n};
      g.h = {1.0 / n, 1.0 / n, 1.0 / n};
      g.bc[3].velocity = {1.0, 0, 0};
      shoal::cfd::FluidSettings s;
      s.density = 1.0;
      s.viscosity = 0.01;
      s.poisson.tolerance = 1e-8;
      shoal::cfd::FluidSolver<Space> solver(Space(), g, s);
      for (int w = 0; w < 5; ++w) solver.step(solver.stable_dt());
      const int steps = n <= 32 ? 50 : (n <= 64 ? 10 : 3);
      long iterations = 0;
      Kokkos::fence();
      const auto t0 = std::chrono::steady_clock::now();
      for (int st = 0; st < steps; ++st) iterations += solver.step(solver.stable_dt()).pressure_iterations;
      Kokkos::fence();
      const double step_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / steps;
      const double cells = double(n) * n * n;
      std::printf("%s,%d,%d,%.0f,%d,%.5f,%.1f,%.3e\n", Space::name(), Space::concurrency(), n, cells, steps, step_s,
                  double(iterations) / steps, cells / step_s);
      std::fflush(stdout);
    }
  }
  Kokkos::finalize();
  return 0;
}
