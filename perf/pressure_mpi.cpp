// perf/pressure_mpi: the pressure solve alone over MPI processes, each backend of
// cfd::PoissonSettings (multigrid: every process solves the whole grid; hypre_pfmg and
// hypre_smg: the grid's x-layers split over the processes, the solution gathered back).
// The operator is perf_poisson's (perf/poisson_problem.hpp: walls on every face, eps between
// 0.4 and 1, n^3 cells), to a relative residual of 1e-8. Per size: setup_s, what a new operator
// costs (the multigrid's coarse levels; hypre's matrix assembly and its PCG + PFMG/SMG setup,
// which runs at the first solve after the update), as the minimum of (update + first solve) less
// solve_s, the minimum of one more solve on the same operator, over alternating rounds. The
// fluid step pays one setup and two solves. CSV on stdout (first process).
//   mpirun -np P perf_pressure_mpi BACKEND [n ...]     default sizes: 64 128
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "cfd/poisson.hpp"
#include "poisson_problem.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

using Space = Kokkos::DefaultExecutionSpace;
using Solver = shoal::cfd::PoissonSolver<Space>;

static double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

int main(int argc, char** argv) {
  shoal::parallel::MpiSession mpi(argc, argv);
  shoal::parallel::set_world(shoal::parallel::make_world_communicator());
  shoal::initialize_kokkos(0);
  int status = 0;
  {
    const auto& world = shoal::parallel::world();
    const std::string name = argc > 1 ? argv[1] : "multigrid";
    shoal::cfd::PoissonSettings settings;
    settings.tolerance = 1e-8;
    settings.max_iterations = 500;
    if (name == "hypre_pfmg") settings.backend = shoal::cfd::PoissonBackend::hypre_pfmg;
    else if (name == "hypre_smg") settings.backend = shoal::cfd::PoissonBackend::hypre_smg;
    else if (name != "multigrid") {
      std::fprintf(stderr, "perf_pressure_mpi: backend must be multigrid, hypre_pfmg or hypre_smg\n");
      status = 2;
    }
    std::vector<int> sizes;
    for (int a = 2; a < argc; ++a) sizes.push_back(std::atoi(argv[a]));
    if (sizes.empty()) sizes = {64, 128};
    if (world.root() && status == 0)
      std::printf("backend,processes,threads,n,cells,iterations,relative_residual,setup_s,solve_s\n");
    for (int n : status == 0 ? sizes : std::vector<int>{}) {
      const double h = 1.0 / n;
      Solver solver(Space(), {n, n, n}, {h, h, h}, {false, false, false}, settings);
      // The coefficients as filled, copied back before each round's update.
      shoal::perf::fill_wall_operator(solver, n);
      std::vector<Kokkos::View<double***, Kokkos::LayoutRight, Kokkos::HostSpace>> coefficients;
      for (int axis = 0; axis < 3; ++axis)
        coefficients.push_back(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), solver.coefficient(axis)));
      Solver::Field x("x", n, n, n), rhs("rhs", n, n, n), rhs0("rhs0", n, n, n);
      shoal::perf::fill_right_hand_side(rhs0, n);
      const int rounds = n <= 64 ? 6 : 3;
      shoal::cfd::PoissonResult res;
      double first_s = 1e300, solve_s = 1e300;
      for (int r = 0; r <= rounds; ++r) {  // round 0 warms up
        for (int axis = 0; axis < 3; ++axis) Kokkos::deep_copy(solver.coefficient(axis), coefficients[axis]);
        Kokkos::deep_copy(x, 0.0);
        Kokkos::deep_copy(rhs, rhs0);
        Kokkos::fence();
        world.max(0.0);  // every process starts together
        const auto t0 = std::chrono::steady_clock::now();
        solver.update_coefficients();
        res = solver.solve(x, rhs);
        Kokkos::fence();
        const double first = world.max(seconds_since(t0));
        Kokkos::deep_copy(x, 0.0);
        Kokkos::deep_copy(rhs, rhs0);
        Kokkos::fence();
        world.max(0.0);
        const auto t1 = std::chrono::steady_clock::now();
        res = solver.solve(x, rhs);
        Kokkos::fence();
        const double again = world.max(seconds_since(t1));
        if (r > 0) {
          solve_s = std::min(solve_s, again);
          first_s = std::min(first_s, first);
        }
      }
      if (world.root())
        std::printf("%s,%d,%d,%d,%.0f,%d,%.2e,%.5f,%.5f\n", name.c_str(), world.size(), Space::concurrency(), n,
                    double(n) * n * n, res.iterations, res.relative_residual, first_s - solve_s, solve_s);
      std::fflush(stdout);
    }
  }
  Kokkos::finalize();
  shoal::parallel::set_world(nullptr);
  return status;
}
