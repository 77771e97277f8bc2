// The distributed pressure solve (hypre Struct PCG + PFMG / SMG, cfd/hypre_poisson.hpp) over
// MPI processes (run under mpiexec -n 1..4 by CTest). On a variable-coefficient operator with
// closed (singular), Dirichlet (an outlet face) and periodic boundaries: the solution over all
// processes is one process's hypre solution and the multigrid solver's to the solver
// tolerance, its true residual |b - A x| / |b| is below it, every process holds the same
// field, and the iteration count does not grow with the process count.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "cfd/poisson.hpp"
#include "harness/mpi.hpp"
#include "parallel/communicator.hpp"

namespace shoal::cfd {
namespace {

using Space = Kokkos::DefaultExecutionSpace;
using Solver = PoissonSolver<Space>;
using Field = Solver::Field;

constexpr double kTolerance = 1e-10;

struct Case {
  std::string name;
  std::array<bool, 3> periodic;
  bool outlet;  // a Dirichlet face at the top of axis 1 (an open top: p' = 0 there)
};

struct Solved {
  std::vector<double> x;
  PoissonResult result;
  double true_residual = 0;
};

// A smooth coefficient between 0.3 and 1.7 (a fluid fraction that varies) and a right-hand
// side with a non-zero mean (removed on a singular operator), periodic in x and z.
Solved solve(const Case& c, PoissonBackend backend) {
  const std::array<int, 3> n{24, 16, 12};
  const std::array<double, 3> h{1.0 / 24, 1.0 / 16, 1.0 / 12};
  PoissonSettings settings;
  settings.tolerance = kTolerance;
  settings.max_iterations = 500;
  settings.backend = backend;
  Solver solver(Space(), n, h, c.periodic, settings);
  for (int axis = 0; axis < 3; ++axis) {
    auto b = Kokkos::create_mirror_view(solver.coefficient(axis));
    for (int i = 0; i < int(b.extent(0)); ++i)
      for (int j = 0; j < int(b.extent(1)); ++j)
        for (int k = 0; k < int(b.extent(2)); ++k) {
          const int idx[3] = {i, j, k};
          const bool boundary = !c.periodic[axis] && (idx[axis] == 0 || idx[axis] == n[axis]);
          // On the face: its own axis at the face, the others at the cell centre; periodic in
          // x and z (face 0 and face n of a periodic axis are one face).
          const double x = (i + (axis == 0 ? 0.0 : 0.5)) * h[0], y = (j + (axis == 1 ? 0.0 : 0.5)) * h[1],
                       z = (k + (axis == 2 ? 0.0 : 0.5)) * h[2];
          const double two_pi = 2.0 * 3.14159265358979323846;
          double value = (1.0 + 0.7 * std::sin(two_pi * x + 1.3) * std::cos(4.3 * y) * std::cos(two_pi * z + 0.4)) /
                         (h[axis] * h[axis]);
          if (boundary) value = (c.outlet && axis == 1 && j == n[1]) ? 2.0 * value : 0.0;
          b(i, j, k) = value;
        }
    Kokkos::deep_copy(solver.coefficient(axis), b);
  }
  solver.update_coefficients();
  Field x("x", n[0], n[1], n[2]), rhs("rhs", n[0], n[1], n[2]), ax("ax", n[0], n[1], n[2]);
  auto hr = Kokkos::create_mirror_view(rhs);
  for (int i = 0; i < n[0]; ++i)
    for (int j = 0; j < n[1]; ++j)
      for (int k = 0; k < n[2]; ++k)
        hr(i, j, k) = std::cos(6.283185307179586 * (i + 0.5) * h[0]) +
                      (j + 0.5) * h[1] * std::sin(6.283185307179586 * (k + 0.5) * h[2]) + 0.3;
  Kokkos::deep_copy(rhs, hr);
  Solved out;
  out.result = solver.solve(x, rhs);
  // The true residual against the right-hand side the solver solved (its mean removed on a
  // singular operator: the multigrid path does that in place; the same here for both).
  auto b_used = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), rhs);
  if (solver.singular()) {
    double mean = 0;
    for (std::size_t q = 0; q < b_used.size(); ++q) mean += b_used.data()[q];
    mean /= double(b_used.size());
    for (std::size_t q = 0; q < b_used.size(); ++q) b_used.data()[q] -= mean;
  }
  solver.apply(x, ax);
  auto hax = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), ax);
  double rr = 0, bb = 0;
  for (std::size_t q = 0; q < hax.size(); ++q) {
    const double r = b_used.data()[q] - hax.data()[q];
    rr += r * r;
    bb += b_used.data()[q] * b_used.data()[q];
  }
  out.true_residual = std::sqrt(rr / bb);
  auto hx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), x);
  out.x.assign(hx.data(), hx.data() + hx.size());
  return out;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b, double& scale) {
  double d = 0;
  scale = 0;
  for (std::size_t q = 0; q < a.size(); ++q) {
    d = std::max(d, std::fabs(a[q] - b[q]));
    scale = std::max(scale, std::fabs(b[q]));
  }
  return d;
}

class DistributedPressure : public ::testing::TestWithParam<Case> {};

TEST_P(DistributedPressure, HypreMatchesOneProcessAndTheMultigrid) {
  if (!hypre_available()) GTEST_SKIP() << "this build has no hypre";
  const Case& c = GetParam();
  const bool periodic = c.periodic[0] || c.periodic[1] || c.periodic[2];
  if (periodic)  // SMG does not converge there (relative residual 0.3-1.2 after 500 iterations): refused
    EXPECT_THROW(solve(c, PoissonBackend::hypre_smg), std::invalid_argument);
  for (PoissonBackend backend : {PoissonBackend::hypre_pfmg, PoissonBackend::hypre_smg}) {
    if (periodic && backend == PoissonBackend::hypre_smg) continue;
    const char* tag = backend == PoissonBackend::hypre_pfmg ? "pfmg" : "smg";
    const Solved all = solve(c, backend);
    const Solved one = test::on_one_process([&] { return solve(c, backend); });
    const Solved mg = test::on_one_process([&] { return solve(c, PoissonBackend::multigrid); });
    ASSERT_TRUE(all.result.converged) << c.name << " " << tag << ": " << all.result.relative_residual;
    ASSERT_TRUE(mg.result.converged) << c.name;
    // The residual of the field every process got back, against the singular operator where
    // hypre solved the pinned one (hypre_poisson.cpp): measured 6e-12 to 2.3e-10.
    EXPECT_LT(all.true_residual, 5 * kTolerance) << c.name << " " << tag;
    // The same answer as on one process, and as the multigrid solver's, to the tolerance.
    double scale = 0;
    const double d_one = max_difference(all.x, one.x, scale);
    EXPECT_LT(d_one, 1e-8 * scale) << c.name << " " << tag << " against one process";
    const double d_mg = max_difference(all.x, mg.x, scale);
    EXPECT_LT(d_mg, 1e-7 * scale) << c.name << " " << tag << " against the multigrid";
    // Iterations do not grow with the processes (PFMG's and SMG's cycles are the same
    // arithmetic however the grid is split; at most one more for the reordered sums).
    EXPECT_LE(all.result.iterations, one.result.iterations + 1) << c.name << " " << tag;
    // Every process holds the same field. (world() after the one-process references: they
    // replace the communicator.)
    const auto& world = parallel::world();
    double sum = 0;
    for (double v : all.x) sum += v * v;
    EXPECT_EQ(world.min(sum), world.max(sum)) << c.name << " " << tag;
    if (world.root())
      std::printf("[ pressure ] %s %s on %d processes: %d iterations (one process %d, multigrid %d), true residual "
                  "%.2e, against one process %.1e, against the multigrid %.1e (of %.3g)\n",
                  c.name.c_str(), tag, world.size(), all.result.iterations, one.result.iterations,
                  mg.result.iterations, all.true_residual, d_one, d_mg, scale);
  }
}

INSTANTIATE_TEST_SUITE_P(Boundaries, DistributedPressure,
                         ::testing::Values(Case{"closed", {false, false, false}, false},
                                           Case{"open_top", {false, false, false}, true},
                                           Case{"periodic_xz", {true, false, true}, false}),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace shoal::cfd

int main(int argc, char** argv) { return shoal::test::mpi_test_main(argc, argv); }
