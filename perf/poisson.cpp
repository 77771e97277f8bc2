// perf/poisson: time of one pressure solve (MG-preconditioned CG to a relative
// residual of 1e-8, variable eps between 0.4 and 1, walls on every face) on n^3
// grids, and the same solve expressed in fine-grid smoother sweeps (one red-black
// Gauss-Seidel sweep over every cell = 1); both timings are the minimum over
// alternating rounds. CSV on stdout.
//   perf_poisson [n ...]        default: 32 64 128 256
// The solver's settings (cfd::PoissonSettings) are read from the environment, each the
// benchmark behind its default (docs/performance.md, "Pressure solve"): SHOAL_MG_TOLERANCE,
// SHOAL_MG_RELAXATION, SHOAL_MG_COARSE_SWEEPS, SHOAL_MG_SMOOTH, SHOAL_MG_COARSE_SMOOTH,
// SHOAL_MG_SMALL_GROWTH, SHOAL_MG_CARRIED=0/1, SHOAL_MG_FUSED=0/1 (0: the device kernels on
// the host), SHOAL_MG_JACOBI=1 (Jacobi- instead of multigrid-preconditioned CG).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cfd/poisson.hpp"
#include "kernels/kokkos_compat.hpp"

using Space = Kokkos::DefaultExecutionSpace;
using Solver = shoal::cfd::PoissonSolver<Space>;

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int main(int argc, char** argv) {
  shoal::initialize_kokkos(0);
  {
    std::vector<int> sizes;
    for (int a = 1; a < argc; ++a) sizes.push_back(std::atoi(argv[a]));
    if (sizes.empty()) sizes = {32, 64, 128, 256};
    std::printf("backend,threads,n,cells,levels,iterations,relative_residual,solve_s,sweep_s,solve_in_sweeps,cells_per_s\n");
    for (int n : sizes) {
      const double h = 1.0 / n;
      Solver solver(Space(), {n, n, n}, {h, h, h}, {false, false, false});
      for (int axis = 0; axis < 3; ++axis) {
        auto b = Kokkos::create_mirror_view(solver.coefficient(axis));
        for (int i = 0; i < int(b.extent(0)); ++i)
          for (int j = 0; j < int(b.extent(1)); ++j)
            for (int k = 0; k < int(b.extent(2)); ++k) {
              const int idx[3] = {i, j, k};
              if (idx[axis] == 0 || idx[axis] == n) {
                b(i, j, k) = 0;
                continue;
              }
              const double x = (i + (axis == 0 ? 0 : 0.5)) * h, y = (j + (axis == 1 ? 0 : 0.5)) * h,
                           z = (k + (axis == 2 ? 0 : 0.5)) * h;
              const double eps = 0.7 + 0.3 * std::sin(2 * shoal::pi * x) * std::cos(3 * shoal::pi * y) *
                                           std::sin(shoal::pi * z + 0.3);
              b(i, j, k) = eps / (h * h);
            }
        Kokkos::deep_copy(solver.coefficient(axis), b);
      }
      solver.update_coefficients();
      solver.settings().tolerance = 1e-8;
      if (const char* e = std::getenv("SHOAL_MG_TOLERANCE")) solver.settings().tolerance = std::atof(e);
      if (const char* e = std::getenv("SHOAL_MG_RELAXATION")) solver.settings().relaxation = std::atof(e);
      if (const char* e = std::getenv("SHOAL_MG_COARSE_SWEEPS")) solver.settings().coarse_sweeps = std::atoi(e);
      if (const char* e = std::getenv("SHOAL_MG_SMOOTH")) solver.settings().pre_smooth = solver.settings().post_smooth = std::atoi(e);
      if (const char* e = std::getenv("SHOAL_MG_COARSE_SMOOTH")) solver.settings().coarse_smooth = std::atoi(e);
      if (const char* e = std::getenv("SHOAL_MG_SMALL_GROWTH")) solver.settings().small_level_growth = std::atoi(e);
      if (const char* e = std::getenv("SHOAL_MG_CARRIED")) solver.settings().carried_product = std::atoi(e) != 0;
      if (const char* e = std::getenv("SHOAL_MG_FUSED")) solver.settings().fused_transfers = std::atoi(e) != 0;
      if (const char* e = std::getenv("SHOAL_MG_JACOBI")) solver.settings().multigrid = std::atoi(e) == 0;
      Solver::Field x("x", n, n, n), rhs("rhs", n, n, n), rhs0("rhs0", n, n, n);
      auto hr = Kokkos::create_mirror_view(rhs0);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          for (int k = 0; k < n; ++k)
            hr(i, j, k) = std::cos(shoal::pi * (i + 0.5) * h) * std::cos(shoal::pi * (j + 0.5) * h) *
                              std::cos(shoal::pi * (k + 0.5) * h) +
                          0.1 * std::sin(12.9898 * i + 78.233 * j + 37.719 * k);
      Kokkos::deep_copy(rhs0, hr);
      // Solves and sweep batches alternate, and each keeps its minimum over the rounds:
      // on a shared VM whose speed drifts by 2x over seconds, timing them apart would
      // put the drift into their ratio.
      const int rounds = n <= 64 ? 10 : (n <= 128 ? 4 : 2);
      const int sweeps = n <= 64 ? 20 : (n <= 128 ? 5 : 2);
      shoal::cfd::PoissonResult res;
      double solve_s = 1e300, sweep_s = 1e300;
      for (int r = 0; r <= rounds; ++r) {  // round 0 warms up
        Kokkos::deep_copy(x, 0.0);
        Kokkos::deep_copy(rhs, rhs0);
        Kokkos::fence();
        const auto t0 = std::chrono::steady_clock::now();
        res = solver.solve(x, rhs);
        Kokkos::fence();
        if (r > 0) solve_s = std::min(solve_s, seconds_since(t0));
        const auto t1 = std::chrono::steady_clock::now();
        for (int s = 0; s < sweeps; ++s) solver.smooth_once(x, rhs);
        Kokkos::fence();
        if (r > 0) sweep_s = std::min(sweep_s, seconds_since(t1) / sweeps);
      }
      const double cells = double(n) * n * n;
      std::printf("%s,%d,%d,%.0f,%d,%d,%.2e,%.5f,%.6f,%.1f,%.3e\n", Space::name(), Space::concurrency(), n, cells,
                  solver.levels(), res.iterations, res.relative_residual, solve_s, sweep_s, solve_s / sweep_s,
                  cells / solve_s);
      std::fflush(stdout);
    }
  }
  Kokkos::finalize();
  return 0;
}
