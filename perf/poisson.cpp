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
#include "poisson_problem.hpp"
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
      shoal::perf::fill_wall_operator(solver, n);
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
      shoal::perf::fill_right_hand_side(rhs0, n);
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
