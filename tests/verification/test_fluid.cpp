// Fluid solver against analytic answers: plane Poiseuille flow, the Taylor-Green
// vortex (space and time order), a fluid at rest in a non-uniform porosity field,
// the variable-eps continuity constraint, and an inflow/outlet channel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "cfd/fluid_solver.hpp"
#include "harness/exec_space.hpp"
#include "harness/record.hpp"

namespace {

using shoal::test::ExecSpace;
using Solver = shoal::cfd::FluidSolver<ExecSpace>;
using shoal::cfd::FaceKind;
using shoal::cfd::Grid;
constexpr double kPi = shoal::pi;
constexpr int G = shoal::cfd::ghost;

Grid box(std::array<int, 3> n, std::array<double, 3> length) {
  Grid g;
  g.n = n;
  for (int d = 0; d < 3; ++d) g.h[d] = length[d] / n[d];
  return g;
}

void make_periodic(Grid& g, int axis) {
  g.bc[2 * axis].kind = g.bc[2 * axis + 1].kind = FaceKind::periodic;
}

template <class View>
auto host(const View& v) {
  return Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
}

// Plane Poiseuille: periodic x and z, no-slip walls at y = 0 and H, driven by a
// uniform pressure gradient (body acceleration G). u = G/(2 nu) y (H - y).
double poiseuille_error(int n) {
  Grid g = box({1, n, 1}, {1.0, 1.0, 1.0});
  make_periodic(g, 0);
  make_periodic(g, 2);
  shoal::cfd::FluidSettings s;
  s.density = 1.0;
  s.viscosity = 0.1;
  s.body_acceleration = {1.0, 0, 0};
  Solver solver(ExecSpace(), g, s);
  // Start from the analytic profile: the discrete steady state differs from it by O(h^2), and
  // that difference (not an O(1) spin-up) is what has to decay: e^{-pi^2} ~ 5e-5 of it by t_end.
  solver.set_velocity([](int axis, double, double y, double) { return axis == 0 ? y * (1 - y) / (2 * 0.1) : 0.0; });
  const double nu = 0.1, t_end = 1.0 / nu;
  while (solver.time() < t_end) solver.step(std::min(solver.stable_dt(), t_end - solver.time() + 1e-15));
  auto u = host(solver.velocity(0));
  const double umax = 1.0 / (8 * nu);
  double err = 0;
  for (int j = 0; j < n; ++j) {
    const double y = (j + 0.5) / n;
    err = std::max(err, std::fabs(u(G, j + G, G) - y * (1 - y) / (2 * nu)) / umax);
  }
  return err;
}

TEST(Fluid, PlanePoiseuilleIsSecondOrderAndWithin1e3At32Cells) {
  const double e8 = poiseuille_error(8), e16 = poiseuille_error(16), e32 = poiseuille_error(32);
  std::printf("  Poiseuille max error / u_max: 8 %.3e, 16 %.3e, 32 %.3e\n", e8, e16, e32);
  for (auto [n, e] : {std::pair<int, double>{8, e8}, {16, e16}, {32, e32}})
    shoal::test::record("poiseuille", "n,max_error_over_umax", shoal::test::row("%d,%.6e", n, e));
  EXPECT_LT(e32, 1e-3);
  EXPECT_NEAR(std::log2(e8 / e16), 2.0, 0.1);
  EXPECT_NEAR(std::log2(e16 / e32), 2.0, 0.1);
}

struct TaylorGreen {
  double velocity_error = 0;  // max over faces, relative to the initial amplitude
  double decay_rate_error = 0;  // |measured - 4 nu| / (4 nu), from KE(t_end)/KE(0)
  std::vector<double> u;      // final u faces (for time-refinement comparisons)
};

TaylorGreen taylor_green(int n, double fixed_dt, shoal::fluid::Limiter limiter, double t_end = 1.0) {
  Grid g = box({n, n, 1}, {2 * kPi, 2 * kPi, 1.0});
  make_periodic(g, 0);
  make_periodic(g, 1);
  make_periodic(g, 2);
  shoal::cfd::FluidSettings s;
  s.density = 1.0;
  s.viscosity = 0.05;
  s.limiter = limiter;
  Solver solver(ExecSpace(), g, s);
  solver.set_velocity([](int axis, double x, double y, double) {
    if (axis == 0) return std::sin(x) * std::cos(y);
    if (axis == 1) return -std::cos(x) * std::sin(y);
    return 0.0;
  });
  const double ke0 = solver.kinetic_energy();
  while (solver.time() < t_end - 1e-12) {
    const double dt = fixed_dt > 0 ? fixed_dt : solver.stable_dt();
    solver.step(std::min(dt, t_end - solver.time()));
  }
  const double nu = s.viscosity, decay = std::exp(-2 * nu * t_end);
  TaylorGreen r;
  auto u = host(solver.velocity(0));
  auto v = host(solver.velocity(1));
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double xf = i * g.h[0], yc = (j + 0.5) * g.h[1], xc = (i + 0.5) * g.h[0], yf = j * g.h[1];
      r.velocity_error = std::max(r.velocity_error, std::fabs(u(i + G, j + G, G) - std::sin(xf) * std::cos(yc) * decay));
      r.velocity_error = std::max(r.velocity_error, std::fabs(v(i + G, j + G, G) + std::cos(xc) * std::sin(yf) * decay));
      r.u.push_back(u(i + G, j + G, G));
    }
  const double rate = -std::log(solver.kinetic_energy() / ke0) / t_end;
  r.decay_rate_error = std::fabs(rate - 4 * nu) / (4 * nu);
  return r;
}

TEST(Fluid, TaylorGreenConvergesAtSecondOrderInSpaceAndTime) {
  // dt from the CFL number: space and time refined together.
  for (auto limiter : {shoal::fluid::Limiter::van_leer, shoal::fluid::Limiter::none}) {
    const auto a = taylor_green(16, 0, limiter), b = taylor_green(32, 0, limiter), c = taylor_green(64, 0, limiter);
    std::printf("  Taylor-Green (limiter %d) velocity error 16/32/64: %.3e %.3e %.3e; decay-rate error %.3e %.3e %.3e\n",
                int(limiter), a.velocity_error, b.velocity_error, c.velocity_error, a.decay_rate_error,
                b.decay_rate_error, c.decay_rate_error);
    const char* name = limiter == shoal::fluid::Limiter::van_leer ? "van_leer" : "none";
    for (auto [n, r] : {std::pair<int, const TaylorGreen*>{16, &a}, {32, &b}, {64, &c}})
      shoal::test::record("taylor_green", "limiter,n,velocity_error,decay_rate_error",
                          shoal::test::row("%s,%d,%.6e,%.6e", name, n, r->velocity_error, r->decay_rate_error));
    EXPECT_GT(std::log2(b.velocity_error / c.velocity_error), 1.8);
    EXPECT_GT(std::log2(b.decay_rate_error / c.decay_rate_error), 1.8);
    EXPECT_LT(c.decay_rate_error, 0.01);
  }
}

TEST(Fluid, TaylorGreenTimeErrorIsSecondOrder) {
  // Same grid, dt halved: the differences between successive solutions shrink 4x.
  const auto lim = shoal::fluid::Limiter::van_leer;
  const auto a = taylor_green(32, 0.05, lim, 2.0), b = taylor_green(32, 0.025, lim, 2.0),
             c = taylor_green(32, 0.0125, lim, 2.0);
  double dab = 0, dbc = 0;
  for (std::size_t i = 0; i < a.u.size(); ++i) {
    dab = std::max(dab, std::fabs(a.u[i] - b.u[i]));
    dbc = std::max(dbc, std::fabs(b.u[i] - c.u[i]));
  }
  std::printf("  Taylor-Green time refinement: |u(dt)-u(dt/2)| %.3e, |u(dt/2)-u(dt/4)| %.3e (dt = 0.05), order %.2f\n", dab, dbc,
              std::log2(dab / dbc));
  shoal::test::record("taylor_green_time", "dt,difference_to_half_step",
                      shoal::test::row("0.05,%.6e\n0.025,%.6e", dab, dbc));
  EXPECT_NEAR(std::log2(dab / dbc), 2.0, 0.25);
}

TEST(Fluid, FluidAtRestInNonUniformPorosityStaysAtRest) {
  Grid g = box({12, 16, 8}, {0.09, 0.12, 0.06});
  shoal::cfd::FluidSettings s;
  s.gravity = {0, -9.81, 0};
  Solver solver(ExecSpace(), g, s);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> porosity(0.4, 1.0);
  solver.set_volume_fraction([&](double, double, double) { return porosity(rng); });
  double worst = 0;
  for (int step = 0; step < 1000; ++step) {
    solver.step(1e-3);
    if (step % 100 == 99)
      for (int d = 0; d < 3; ++d) {
        auto v = host(solver.velocity(d));
        for (std::size_t i = 0; i < v.size(); ++i) worst = std::max(worst, std::fabs(v.data()[i]));
      }
  }
  std::printf("  rest in random eps field: max |u| after 1000 steps %.3e m/s\n", worst);
  EXPECT_LT(worst, 1e-10);
  // The reported total pressure is hydrostatic: rho g (top - y).
  const auto frame = solver.grid_frame();
  const auto& p = frame.cell_fields[1];
  ASSERT_EQ(p.name, "pressure");
  for (int j = 0; j < 16; ++j) {
    const double y = (j + 0.5) * g.h[1];
    EXPECT_NEAR(p.data[(0 * 16 + j) * 12 + 3], 1000 * 9.81 * (0.12 - y), 1e-6);
  }
}

TEST(Fluid, ProjectionSatisfiesVariablePorosityContinuity) {
  Grid g = box({16, 12, 8}, {1.0, 0.75, 0.5});
  make_periodic(g, 2);
  shoal::cfd::FluidSettings s;
  s.poisson.tolerance = 1e-12;
  Solver solver(ExecSpace(), g, s);
  solver.set_volume_fraction([](double x, double y, double) { return 0.6 + 0.3 * std::sin(3 * x) * std::cos(2 * y); });
  solver.set_velocity([](int axis, double x, double y, double z) {
    return axis == 0 ? std::sin(5 * y + z) : axis == 1 ? std::cos(4 * x) * z : x * y;
  });
  // eps changes during the step, as when grains move through the cells; in a closed
  // box the total fluid volume cannot change, so the change has zero mean.
  auto next = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), solver.volume_fraction_next());
  double mean = 0;
  for (int i = G; i < G + 16; ++i)
    for (int j = G; j < G + 12; ++j) mean += std::sin(0.7 * i + 0.3 * j) / (16 * 12);
  for (int i = G; i < G + 16; ++i)
    for (int j = G; j < G + 12; ++j)
      for (int k = G; k < G + 8; ++k) next(i, j, k) += 0.01 * (std::sin(0.7 * i + 0.3 * j) - mean);
  Kokkos::deep_copy(solver.volume_fraction_next(), next);
  const double dt = 1e-3;
  const double before = solver.continuity_residual(dt);
  const auto info = solver.step(dt);
  std::printf("  continuity residual before %.3e, after %.3e (1/s), %d pressure iterations\n", before,
              info.continuity_residual, info.pressure_iterations);
  EXPECT_TRUE(info.converged);
  EXPECT_GT(before, 1.0);
  EXPECT_LT(info.continuity_residual, 1e-8 * before);
}

TEST(Fluid, UniformInflowLeavesThroughTheOutletUnchanged) {
  Grid g = box({16, 8, 1}, {2.0, 1.0, 0.1});
  g.bc[0].kind = FaceKind::inflow;
  g.bc[0].velocity = {0.3, 0, 0};
  g.bc[1].kind = FaceKind::outlet;
  g.bc[2].kind = g.bc[3].kind = FaceKind::slip;
  make_periodic(g, 2);
  shoal::cfd::FluidSettings s;
  s.viscosity = 1e-2;
  Solver solver(ExecSpace(), g, s);
  EXPECT_FALSE(solver.poisson().singular());
  for (int step = 0; step < 200; ++step) solver.step(solver.stable_dt());
  auto u = host(solver.velocity(0));
  auto v = host(solver.velocity(1));
  double worst = 0;
  for (int i = 0; i <= 16; ++i)
    for (int j = 0; j < 8; ++j) {
      worst = std::max(worst, std::fabs(u(i + G, j + G, G) - 0.3));
      worst = std::max(worst, std::fabs(v(std::min(i, 15) + G, j + G, G)));
    }
  std::printf("  inflow/outlet channel: max deviation from uniform 0.3 m/s: %.3e\n", worst);
  EXPECT_LT(worst, 1e-9);
}

}  // namespace
