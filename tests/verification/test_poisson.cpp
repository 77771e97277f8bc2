// Pressure solver: second-order accuracy on manufactured solutions (constant and
// variable coefficient, walls and periodic axes), and a multigrid-preconditioned CG
// whose iteration count to 1e-10 does not grow with the grid.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <memory>
#include <random>
#include <utility>
#include <vector>

#include "cfd/poisson.hpp"
#include "harness/exec_space.hpp"
#include "harness/record.hpp"
#include "kernels/kokkos_compat.hpp"

namespace {

using shoal::test::ExecSpace;
using Solver = shoal::cfd::PoissonSolver<ExecSpace>;
using Field = Solver::Field;
constexpr double kPi = shoal::pi;

using Fn = std::function<double(double, double, double)>;

struct Problem {
  std::array<int, 3> n;
  std::array<double, 3> length{1, 1, 1};
  std::array<bool, 3> periodic{false, false, false};
  Fn coefficient;  // eps(x, y, z), on faces
  Fn exact;        // p
  Fn source;       // -div(eps grad p)
};

struct Outcome {
  double max_error = 0;
  double true_residual = 0;  // |b - A x| / |b| of the returned x (b with its mean removed when singular)
  std::vector<double> solution;
  shoal::cfd::PoissonResult solve;
};

std::unique_ptr<Solver> make_solver(const Problem& pb, shoal::cfd::PoissonSettings settings) {
  std::array<double, 3> h;
  for (int d = 0; d < 3; ++d) h[d] = pb.length[d] / pb.n[d];
  auto owned = std::make_unique<Solver>(ExecSpace(), pb.n, h, pb.periodic, settings);
  Solver& solver = *owned;
  for (int axis = 0; axis < 3; ++axis) {
    auto b = Kokkos::create_mirror_view(solver.coefficient(axis));
    for (int i = 0; i < int(b.extent(0)); ++i)
      for (int j = 0; j < int(b.extent(1)); ++j)
        for (int k = 0; k < int(b.extent(2)); ++k) {
          const int idx[3] = {i, j, k};
          double x[3];
          bool boundary = false;
          for (int d = 0; d < 3; ++d) {
            x[d] = (idx[d] + (d == axis ? 0.0 : 0.5)) * h[d];
            if (d == axis && !pb.periodic[d] && (idx[d] == 0 || idx[d] == pb.n[d])) boundary = true;
          }
          b(i, j, k) = boundary ? 0.0 : pb.coefficient(x[0], x[1], x[2]) / (h[axis] * h[axis]);
        }
    Kokkos::deep_copy(solver.coefficient(axis), b);
  }
  solver.update_coefficients();
  return owned;
}

Outcome run(const Problem& pb, shoal::cfd::PoissonSettings settings = {}) {
  std::array<double, 3> h;
  for (int d = 0; d < 3; ++d) h[d] = pb.length[d] / pb.n[d];
  auto owned = make_solver(pb, settings);
  Solver& solver = *owned;
  Field x("x", pb.n[0], pb.n[1], pb.n[2]), rhs("rhs", pb.n[0], pb.n[1], pb.n[2]);
  auto hr = Kokkos::create_mirror_view(rhs);
  for (int i = 0; i < pb.n[0]; ++i)
    for (int j = 0; j < pb.n[1]; ++j)
      for (int k = 0; k < pb.n[2]; ++k)
        hr(i, j, k) = pb.source((i + 0.5) * h[0], (j + 0.5) * h[1], (k + 0.5) * h[2]);
  Kokkos::deep_copy(rhs, hr);
  Outcome out;
  out.solve = solver.solve(x, rhs);
  {
    Field ax("ax", pb.n[0], pb.n[1], pb.n[2]);
    solver.apply(x, ax);
    auto gb = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), rhs);
    auto gax = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), ax);
    double rr = 0, bb = 0;
    for (std::size_t c = 0; c < gb.size(); ++c) {
      rr += (gb.data()[c] - gax.data()[c]) * (gb.data()[c] - gax.data()[c]);
      bb += gb.data()[c] * gb.data()[c];
    }
    out.true_residual = bb > 0 ? std::sqrt(rr / bb) : 0.0;
  }
  auto hx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), x);
  out.solution.assign(hx.data(), hx.data() + hx.size());
  // Compare up to the constant of a singular problem.
  double mean_num = 0, mean_exact = 0;
  const double cells = double(pb.n[0]) * pb.n[1] * pb.n[2];
  for (int i = 0; i < pb.n[0]; ++i)
    for (int j = 0; j < pb.n[1]; ++j)
      for (int k = 0; k < pb.n[2]; ++k) {
        mean_num += hx(i, j, k) / cells;
        mean_exact += pb.exact((i + 0.5) * h[0], (j + 0.5) * h[1], (k + 0.5) * h[2]) / cells;
      }
  for (int i = 0; i < pb.n[0]; ++i)
    for (int j = 0; j < pb.n[1]; ++j)
      for (int k = 0; k < pb.n[2]; ++k) {
        const double e = (hx(i, j, k) - mean_num) -
                         (pb.exact((i + 0.5) * h[0], (j + 0.5) * h[1], (k + 0.5) * h[2]) - mean_exact);
        out.max_error = std::max(out.max_error, std::fabs(e));
      }
  return out;
}

// p = cos(pi x) cos(pi y) cos(pi z) satisfies the wall (Neumann) condition;
// eps = 1 + x/2 varies across the box.
Problem variable_walls(int n) {
  Problem pb;
  pb.n = {n, n, n};
  pb.coefficient = [](double x, double, double) { return 1 + 0.5 * x; };
  pb.exact = [](double x, double y, double z) { return std::cos(kPi * x) * std::cos(kPi * y) * std::cos(kPi * z); };
  pb.source = [](double x, double y, double z) {
    const double p = std::cos(kPi * x) * std::cos(kPi * y) * std::cos(kPi * z);
    return (1 + 0.5 * x) * 3 * kPi * kPi * p + 0.5 * kPi * std::sin(kPi * x) * std::cos(kPi * y) * std::cos(kPi * z);
  };
  return pb;
}

TEST(Poisson, ManufacturedVariableCoefficientIsSecondOrder) {
  double previous = 0;
  for (int n : {8, 16, 32}) {
    const Outcome o = run(variable_walls(n));
    ASSERT_TRUE(o.solve.converged) << n;
    std::printf("  variable eps, walls, %d^3: max error %.3e, %d iterations\n", n, o.max_error, o.solve.iterations);
    shoal::test::record("poisson_convergence", "case,n,h,max_error,iterations",
                        shoal::test::row("variable_eps_walls,%d,%.6e,%.6e,%d", n, 1.0 / n, o.max_error, o.solve.iterations));
    if (previous > 0) {
      const double order = std::log2(previous / o.max_error);
      EXPECT_GT(order, 1.85) << "n = " << n;
      EXPECT_LT(order, 2.3) << "n = " << n;
    }
    previous = o.max_error;
  }
}

// Spacing ratio 3 : 2 : 1 like the study's 9d x 6d x 3d cells (2m x 3m x 6m cells of a unit
// cube); x, z periodic, y walls; eps varies in y.
Problem anisotropic_periodic(int m) {
  Problem pb;
  pb.n = {2 * m, 3 * m, 6 * m};
  pb.periodic = {true, false, true};
  pb.coefficient = [](double, double y, double) { return 0.5 + 0.4 * y; };
  pb.exact = [](double x, double y, double z) {
    return std::sin(2 * kPi * x) * std::cos(kPi * y) * std::cos(2 * kPi * z);
  };
  pb.source = [](double x, double y, double z) {
    const double p = std::sin(2 * kPi * x) * std::cos(kPi * y) * std::cos(2 * kPi * z);
    const double dpdy = -kPi * std::sin(2 * kPi * x) * std::sin(kPi * y) * std::cos(2 * kPi * z);
    return (0.5 + 0.4 * y) * 9 * kPi * kPi * p - 0.4 * dpdy;
  };
  return pb;
}

TEST(Poisson, PeriodicAnisotropicIsSecondOrder) {
  double previous = 0;
  for (int m : {4, 8, 16}) {
    const Problem pb = anisotropic_periodic(m);
    const Outcome o = run(pb);
    ASSERT_TRUE(o.solve.converged);
    EXPECT_LE(o.solve.iterations, 20) << "semi-coarsening of anisotropic cells should keep MG-CG fast";
    std::printf("  anisotropic periodic %dx%dx%d: max error %.3e, %d iterations\n", pb.n[0], pb.n[1], pb.n[2],
                o.max_error, o.solve.iterations);
    shoal::test::record("poisson_convergence", "case,n,h,max_error,iterations",
                        shoal::test::row("anisotropic_periodic,%d,%.6e,%.6e,%d", pb.n[0], 1.0 / pb.n[0], o.max_error,
                                         o.solve.iterations));
    if (previous > 0) {
      EXPECT_GT(std::log2(previous / o.max_error), 1.85);
    }
    previous = o.max_error;
  }
}

TEST(Poisson, DirichletOutletFaceIsNonSingular) {
  // p = sin(pi y / 2): p = 0 on y = 0 (Dirichlet, beta = 2 eps / h^2 at that face),
  // dp/dy = 0 on y = 1 (wall).
  for (int n : {16, 32}) {
    Problem pb;
    pb.n = {2, n, 2};
    pb.periodic = {true, false, true};
    pb.coefficient = [](double, double, double) { return 1.0; };
    pb.exact = [](double, double y, double) { return std::sin(0.5 * kPi * y); };
    pb.source = [](double, double y, double) { return 0.25 * kPi * kPi * std::sin(0.5 * kPi * y); };
    std::array<double, 3> h{1.0 / 2, 1.0 / n, 1.0 / 2};
    Solver solver(ExecSpace(), pb.n, h, pb.periodic);
    for (int axis = 0; axis < 3; ++axis) {
      auto b = Kokkos::create_mirror_view(solver.coefficient(axis));
      Kokkos::deep_copy(b, 1.0 / (h[axis] * h[axis]));
      if (axis == 1)
        for (int i = 0; i < 2; ++i)
          for (int k = 0; k < 2; ++k) {
            b(i, 0, k) = 2.0 / (h[1] * h[1]);
            b(i, n, k) = 0.0;
          }
      Kokkos::deep_copy(solver.coefficient(axis), b);
    }
    solver.update_coefficients();
    EXPECT_FALSE(solver.singular());
    Field x("x", 2, n, 2), rhs("rhs", 2, n, 2);
    auto hr = Kokkos::create_mirror_view(rhs);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < 2; ++k) hr(i, j, k) = pb.source(0, (j + 0.5) * h[1], 0);
    Kokkos::deep_copy(rhs, hr);
    const auto res = solver.solve(x, rhs);
    ASSERT_TRUE(res.converged);
    auto hx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), x);
    double err = 0;
    for (int j = 0; j < n; ++j) err = std::max(err, std::fabs(hx(0, j, 0) - pb.exact(0, (j + 0.5) * h[1], 0)));
    std::printf("  Dirichlet face, n = %d: max error %.3e (absolute, no constant removed)\n", n, err);
    EXPECT_LT(err, 2.0 / (n * n));
  }
}

TEST(Poisson, MultigridIterationsDoNotGrowWithTheGrid) {
  // A packed-bed-like field: eps between 0.4 and 1, variable in all directions.
  auto bed = [](int n) {
    Problem pb = variable_walls(n);
    pb.coefficient = [](double x, double y, double z) {
      return 0.7 + 0.3 * std::sin(2 * kPi * x) * std::cos(3 * kPi * y) * std::sin(kPi * z + 0.3);
    };
    return pb;
  };
  int first = 0, last = 0;
  const int largest = std::is_same<ExecSpace, Kokkos::Serial>::value ? 64 : 128;
  for (int n = 16; n <= largest; n *= 2) {
    const Outcome o = run(bed(n));
    ASSERT_TRUE(o.solve.converged) << n;
    EXPECT_LE(o.solve.relative_residual, 1e-10);
    std::printf("  %d^3: %d MG-CG iterations to %.1e\n", n, o.solve.iterations, o.solve.relative_residual);
    shoal::test::record("poisson_iterations", "n,iterations,relative_residual",
                        shoal::test::row("%d,%d,%.3e", n, o.solve.iterations, o.solve.relative_residual));
    if (n == 16) first = o.solve.iterations;
    last = o.solve.iterations;
    EXPECT_LE(o.solve.iterations, 20) << n;
  }
  EXPECT_LE(last, first + 2) << "iteration count grows with the grid";
}

TEST(Poisson, VariableVCycleReducesTheResidualFasterThanThePlainV) {
  // Levels of fewer than small_level_cells cells and at most 1/small_level_ratio of the
  // finest level's smoothing twice as often per level (PoissonSettings::small_level_growth;
  // at 32^3 the 8^3 and 4^3 levels) make the coarse correction closer to exact:
  // after the same number of iterations the residual must be clearly smaller.
  Problem pb = variable_walls(32);
  pb.coefficient = [](double x, double y, double z) {
    return 0.7 + 0.3 * std::sin(2 * kPi * x) * std::cos(3 * kPi * y) * std::sin(kPi * z + 0.3);
  };
  shoal::cfd::PoissonSettings plain, grown;
  plain.tolerance = grown.tolerance = 1e-15;
  plain.max_iterations = grown.max_iterations = 7;
  plain.small_level_growth = 1;
  const Outcome a = run(pb, plain), b = run(pb, grown);
  std::printf("  32^3 after 7 iterations: plain V %.3e, variable V %.3e\n", a.solve.relative_residual,
              b.solve.relative_residual);
  EXPECT_EQ(a.solve.iterations, 7);
  EXPECT_EQ(b.solve.iterations, 7);
  EXPECT_LT(b.solve.relative_residual, 0.9 * a.solve.relative_residual);
}

TEST(Poisson, JacobiCgNeedsFarMoreIterationsThanMultigrid) {
  shoal::cfd::PoissonSettings jacobi;
  jacobi.multigrid = false;
  jacobi.max_iterations = 2000;
  const Outcome mg = run(variable_walls(32));
  const Outcome plain = run(variable_walls(32), jacobi);
  ASSERT_TRUE(plain.solve.converged);
  std::printf("  32^3: MG-CG %d vs Jacobi-CG %d iterations\n", mg.solve.iterations, plain.solve.iterations);
  shoal::test::record("poisson_jacobi", "n,mg_cg_iterations,jacobi_cg_iterations",
                      shoal::test::row("32,%d,%d", mg.solve.iterations, plain.solve.iterations));
  EXPECT_GT(plain.solve.iterations, 4 * mg.solve.iterations);
  EXPECT_NEAR(plain.max_error, mg.max_error, 1e-3 * mg.max_error + 1e-9);
}

// The 3:2:1 periodic/wall box of the study's cells (semi-coarsened) and a
// variable-coefficient walled cube: the two MG code paths and an SOR factor.
/// Largest |a - b| over the cells, and the largest |a| (the scale it is measured against).
std::pair<double, double> max_difference(const Outcome& a, const Outcome& b) {
  double diff = 0, scale = 0;
  for (std::size_t c = 0; c < a.solution.size(); ++c) {
    diff = std::max(diff, std::fabs(a.solution[c] - b.solution[c]));
    scale = std::max(scale, std::fabs(a.solution[c]));
  }
  return {diff, scale};
}

std::vector<Problem> path_problems() { return {variable_walls(16), anisotropic_periodic(4)}; }

TEST(Poisson, HostFusedTransfersMatchTheGenericPath) {
  // On host backends residual+restriction and prolongation run row-fused; the
  // generic path (what a GPU runs) must give the same operator: same iterations,
  // same solution to round-off, for exact (omega = 1) and SOR sweeps.
  for (const Problem& pb : path_problems())
    for (double omega : {1.0, 1.2}) {
      shoal::cfd::PoissonSettings fused, generic;
      fused.relaxation = generic.relaxation = omega;
      generic.fused_transfers = false;
      const Outcome a = run(pb, fused), b = run(pb, generic);
      ASSERT_TRUE(a.solve.converged && b.solve.converged);
      EXPECT_NEAR(a.solve.iterations, b.solve.iterations, 1) << omega;
      const auto [diff, scale] = max_difference(a, b);
      std::printf("  %dx%dx%d, omega %.1f: %d / %d iterations, max difference %.2e of %.2e\n", pb.n[0], pb.n[1],
                  pb.n[2], omega, a.solve.iterations, b.solve.iterations, diff, scale);
      EXPECT_LT(diff, 1e-8 * scale);
    }
}

TEST(Poisson, CarriedProductGivesTheIteratesOfTheFullProduct) {
  // q = A p carried as A z + beta q_old, A z taken from the V-cycle's exact last red pass
  // (the stencil on black cells only), must reproduce CG with a full matrix-vector
  // product: the same iterations, the same solution to round-off, and a true residual
  // |b - A x| / |b| at the tolerance (the recurrence must not drift away from A x).
  for (const Problem& pb : path_problems())
    for (bool fused_path : {true, false}) {
      shoal::cfd::PoissonSettings carried, full;
      carried.fused_transfers = full.fused_transfers = fused_path;
      full.carried_product = false;
      const Outcome a = run(pb, carried), b = run(pb, full);
      ASSERT_TRUE(a.solve.converged && b.solve.converged);
      EXPECT_EQ(a.solve.iterations, b.solve.iterations);
      const auto [diff, scale] = max_difference(a, b);
      std::printf("  %dx%dx%d %s: %d / %d iterations, max difference %.2e of %.2e, true residual %.2e (reported %.2e)\n",
                  pb.n[0], pb.n[1], pb.n[2], fused_path ? "fused" : "generic", a.solve.iterations, b.solve.iterations,
                  diff, scale, a.true_residual, a.solve.relative_residual);
      EXPECT_LT(diff, 1e-8 * scale);
      EXPECT_LT(a.true_residual, 2 * carried.tolerance);
    }
}

TEST(Poisson, MultigridPreconditionerIsSymmetric) {
  // CG needs M = M^T: (M r1) . r2 = r1 . (M r2) for random r1, r2, on both paths,
  // with the coarse-level sweeps and the fused r.z.
  for (const Problem& pb : path_problems())
    for (bool fused_path : {true, false}) {
      shoal::cfd::PoissonSettings settings;
      settings.fused_transfers = fused_path;
      auto solver = make_solver(pb, settings);
      Field r1("r1", pb.n[0], pb.n[1], pb.n[2]), r2("r2", pb.n[0], pb.n[1], pb.n[2]);
      Field z1("z1", pb.n[0], pb.n[1], pb.n[2]), z2("z2", pb.n[0], pb.n[1], pb.n[2]);
      auto h1 = Kokkos::create_mirror_view(r1), h2 = Kokkos::create_mirror_view(r2);
      std::mt19937 rng(7);
      std::uniform_real_distribution<double> u(-1, 1);
      for (std::size_t c = 0; c < h1.size(); ++c) {
        h1.data()[c] = u(rng);
        h2.data()[c] = u(rng);
      }
      Kokkos::deep_copy(r1, h1);
      Kokkos::deep_copy(r2, h2);
      const double r1z1 = solver->precondition(r1, z1);
      solver->precondition(r2, z2);
      auto g1 = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), z1);
      auto g2 = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), z2);
      double z1r2 = 0, r1z2 = 0, r1z1_host = 0;
      for (std::size_t c = 0; c < h1.size(); ++c) {
        z1r2 += g1.data()[c] * h2.data()[c];
        r1z2 += h1.data()[c] * g2.data()[c];
        r1z1_host += h1.data()[c] * g1.data()[c];
      }
      std::printf("  %dx%dx%d %s: (M r1).r2 = %.12e, r1.(M r2) = %.12e\n", pb.n[0], pb.n[1], pb.n[2],
                  fused_path ? "fused" : "generic", z1r2, r1z2);
      EXPECT_NEAR(z1r2, r1z2, 1e-10 * std::fabs(z1r2));
      EXPECT_GT(r1z1, 0);  // positive definite on a random vector
      EXPECT_NEAR(r1z1, r1z1_host, 1e-10 * r1z1);  // the dot returned by the V-cycle's last sweep
    }
}

}  // namespace
