// Lid-driven cavity at Re = 100 and 1000 on 128^2 against the centreline
// velocities of Ghia, Ghia & Shin (1982), J. Comput. Phys. 48, 387 (Tables I, II).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "cfd/fluid_solver.hpp"
#include "harness/exec_space.hpp"
#include "harness/record.hpp"

namespace {

using shoal::test::ExecSpace;
using Solver = shoal::cfd::FluidSolver<ExecSpace>;
using shoal::cfd::FaceKind;
constexpr int G = shoal::cfd::ghost;

// u on the vertical centreline x = 0.5 at these y; v on the horizontal one y = 0.5 at these x.
const std::vector<double> kGhiaY = {0.9766, 0.9688, 0.9609, 0.9531, 0.8516, 0.7344, 0.6172,
                                    0.5000, 0.4531, 0.2813, 0.1719, 0.1016, 0.0703, 0.0625, 0.0547};
const std::vector<double> kGhiaU100 = {0.84123,  0.78871,  0.73722,  0.68717,  0.23151,  0.00332,  -0.13641, -0.20581,
                                       -0.21090, -0.15662, -0.10150, -0.06434, -0.04775, -0.04192, -0.03717};
const std::vector<double> kGhiaU1000 = {0.65928,  0.57492,  0.51117,  0.46604,  0.33304,  0.18719,  0.05702, -0.06080,
                                        -0.10648, -0.27805, -0.38289, -0.29730, -0.22220, -0.20196, -0.18109};
const std::vector<double> kGhiaX = {0.9688, 0.9609, 0.9531, 0.9453, 0.9063, 0.8594, 0.8047, 0.5000,
                                    0.2344, 0.2266, 0.1563, 0.0938, 0.0781, 0.0703, 0.0625};
const std::vector<double> kGhiaV100 = {-0.05906, -0.07391, -0.08864, -0.10313, -0.16914, -0.22445, -0.24533, 0.05454,
                                       0.17527,  0.17507,  0.16077,  0.12317,  0.10890,  0.10091,  0.09233};
const std::vector<double> kGhiaV1000 = {-0.21388, -0.27669, -0.33714, -0.39188, -0.51550, -0.42665, -0.31966, 0.02526,
                                        0.32235,  0.33075,  0.37095,  0.32627,  0.30353,  0.29012,  0.27485};

/// Linear interpolation of samples at (k + 0.5) h, with wall values at 0 and 1.
double sample(const std::vector<double>& values, double lo_wall, double hi_wall, double s) {
  const int n = int(values.size());
  const double pos = s * n - 0.5;
  const int k = int(std::floor(pos));
  const double w = pos - k;
  const double a = k < 0 ? 2 * lo_wall - values[0] : values[k];
  const double b = k + 1 >= n ? 2 * hi_wall - values[n - 1] : values[k + 1];
  return (1 - w) * a + w * b;
}

struct CavityResult {
  double u_error = 0, v_error = 0;  // max over Ghia's points, relative to the lid speed
  double t = 0;
  long steps = 0;
  double seconds = 0;
};

using HostField = Kokkos::View<double***, Kokkos::LayoutRight, Kokkos::HostSpace>;

/// A converged coarse solution, to start the next finer grid from (grid sequencing:
/// the steady state does not depend on the initial field, and most of the spin-up
/// then happens where steps are cheap).
struct Coarse {
  int n = 0;
  HostField u, v;
  /// Bilinear interpolation of a ghosted staggered array; (ox, oy) = 0 on faces, 0.5 at centres.
  static double interp(const HostField& f, int n, double ox, double oy, double x, double y) {
    const double fx = x * n - ox, fy = y * n - oy;
    const int i = int(std::floor(fx)), j = int(std::floor(fy));
    const double a = fx - i, b = fy - j;
    auto F = [&](int ii, int jj) { return f(std::clamp(ii, -G, n + G - 1) + G, std::clamp(jj, -G, n + G - 1) + G, G); };
    return (1 - a) * (1 - b) * F(i, j) + a * (1 - b) * F(i + 1, j) + (1 - a) * b * F(i, j + 1) + a * b * F(i + 1, j + 1);
  }
};

CavityResult cavity(int n, double reynolds, const std::vector<double>& ghia_u, const std::vector<double>& ghia_v,
                    double t_max, double steady_rate, Coarse* start_from, Coarse* keep) {
  shoal::cfd::Grid g;
  g.n = {n, n, 1};
  g.h = {1.0 / n, 1.0 / n, 1.0 / n};
  g.bc[3].velocity = {1.0, 0, 0};  // the lid: y = 1 moves at U = 1
  g.bc[4].kind = g.bc[5].kind = FaceKind::periodic;
  shoal::cfd::FluidSettings s;
  s.density = 1.0;
  s.viscosity = 1.0 / reynolds;
  s.poisson.tolerance = 1e-8;
  s.cfl = 0.8;  // only the steady state is compared: the largest stable step
  Solver solver(ExecSpace(), g, s);
  if (start_from && start_from->n > 0) {
    const Coarse& c = *start_from;
    solver.set_velocity([&](int axis, double x, double y, double) {
      if (axis == 0) return Coarse::interp(c.u, c.n, 0.0, 0.5, x, y);
      if (axis == 1) return Coarse::interp(c.v, c.n, 0.5, 0.0, x, y);
      return 0.0;
    });
  }
  const auto start = std::chrono::steady_clock::now();
  // March to the steady state: stop when u changes by less than steady_rate U per unit time.
  // (Separate host copies: a mirror of a host View would alias it.)
  const auto ext = solver.velocity(0).layout();
  HostField previous("previous", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
  HostField now("now", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
  Kokkos::deep_copy(previous, solver.velocity(0));
  double t_check = 0, rate = 0;
  while (solver.time() < t_max) {
    solver.step(solver.stable_dt());
    if (solver.time() - t_check > 1.0) {
      Kokkos::deep_copy(now, solver.velocity(0));
      double change = 0;
      for (std::size_t i = 0; i < now.size(); ++i) change = std::max(change, std::fabs(now.data()[i] - previous.data()[i]));
      rate = change / (solver.time() - t_check);
      Kokkos::deep_copy(previous, now);
      t_check = solver.time();
      if (rate < steady_rate) break;
    }
  }
  CavityResult r;
  r.t = solver.time();
  r.steps = solver.steps();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  HostField u("u", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
  HostField v("v", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
  Kokkos::deep_copy(u, solver.velocity(0));
  Kokkos::deep_copy(v, solver.velocity(1));
  if (keep) {
    keep->n = n;
    keep->u = u;
    keep->v = v;
  }
  std::vector<double> ucol(n), vrow(n);
  for (int j = 0; j < n; ++j) ucol[j] = u(n / 2 + G, j + G, G);  // face x = 0.5, cells along y
  for (int i = 0; i < n; ++i) vrow[i] = v(i + G, n / 2 + G, G);  // face y = 0.5, cells along x
  if (n == 128) {
    const std::string table = "cavity_re" + std::to_string(int(reynolds));
    const char* header = "line,coordinate,shoal,ghia";
    for (int j = 0; j < n; ++j) shoal::test::record(table, header, shoal::test::row("u_vertical,%.6f,%.6f,", (j + 0.5) / n, ucol[j]));
    for (int i = 0; i < n; ++i) shoal::test::record(table, header, shoal::test::row("v_horizontal,%.6f,%.6f,", (i + 0.5) / n, vrow[i]));
    for (std::size_t p = 0; p < kGhiaY.size(); ++p)
      shoal::test::record(table, header, shoal::test::row("u_vertical,%.4f,,%.5f", kGhiaY[p], ghia_u[p]));
    for (std::size_t p = 0; p < kGhiaX.size(); ++p)
      shoal::test::record(table, header, shoal::test::row("v_horizontal,%.4f,,%.5f", kGhiaX[p], ghia_v[p]));
  }
  for (std::size_t p = 0; p < kGhiaY.size(); ++p)
    r.u_error = std::max(r.u_error, std::fabs(sample(ucol, 0.0, 1.0, kGhiaY[p]) - ghia_u[p]));
  for (std::size_t p = 0; p < kGhiaX.size(); ++p)
    r.v_error = std::max(r.v_error, std::fabs(sample(vrow, 0.0, 0.0, kGhiaX[p]) - ghia_v[p]));
  std::printf("    %d^2: t = %.1f, %ld steps, %.1f s, final du/dt %.1e, max |u - Ghia| %.4f, max |v - Ghia| %.4f\n", n,
              r.t, r.steps, r.seconds, rate, r.u_error, r.v_error);
  return r;
}

/// 32^2 -> 64^2 -> 128^2, each level marched to a steady state from the previous one.
CavityResult sequenced_cavity(double reynolds, const std::vector<double>& ghia_u, const std::vector<double>& ghia_v,
                              double t_max) {
  Coarse a, b;
  cavity(32, reynolds, ghia_u, ghia_v, t_max, 1e-3, nullptr, &a);
  cavity(64, reynolds, ghia_u, ghia_v, t_max, 1e-3, &a, &b);
  return cavity(128, reynolds, ghia_u, ghia_v, t_max, 3e-4, &b, nullptr);
}

// The 128^2 runs take minutes on one core: they run on the parallel backends only, and Serial
// runs the 64^2 level below.
bool parallel_backend() { return !std::is_same<ExecSpace, Kokkos::Serial>::value; }

// Every backend, Serial included: Re 100 at 64^2 (32^2 -> 64^2, ~10 s on one core). The same 2%
// band as 128^2: at Re 100 the deviation from Ghia et al. is not the grid's (measured 0.0038 u,
// 0.0076 v at 64^2 against 0.0049, 0.0088 at 128^2), it is the reference's own accuracy (their
// 129^2 grid) and the interpolation to their sample points.
TEST(Cavity, Re100At64MatchesGhiaOnEveryBackend) {
  Coarse a;
  cavity(32, 100, kGhiaU100, kGhiaV100, 60, 1e-3, nullptr, &a);
  const auto r = cavity(64, 100, kGhiaU100, kGhiaV100, 60, 1e-3, &a, nullptr);
  std::printf("  Re 100, 64^2: max |u - Ghia| %.4f, max |v - Ghia| %.4f (lid = 1) at t = %.1f, %ld steps\n",
              r.u_error, r.v_error, r.t, r.steps);
  EXPECT_LT(r.u_error, 0.02);
  EXPECT_LT(r.v_error, 0.02);
}

TEST(Cavity, Re100MatchesGhiaWithin2PercentOfTheLidSpeed) {
  if (!parallel_backend()) GTEST_SKIP() << "128^2 cavity runs on the parallel backends";
  const auto r = sequenced_cavity(100, kGhiaU100, kGhiaV100, 60);
  std::printf("  Re 100, 128^2: max |u - Ghia| %.4f, max |v - Ghia| %.4f (lid = 1) at t = %.1f, %ld steps, %.1f s\n",
              r.u_error, r.v_error, r.t, r.steps, r.seconds);
  EXPECT_LT(r.u_error, 0.02);
  EXPECT_LT(r.v_error, 0.02);
}

TEST(Cavity, Re1000MatchesGhiaWithin2PercentOfTheLidSpeed) {
  if (!parallel_backend()) GTEST_SKIP() << "128^2 cavity runs on the parallel backends";
  const auto r = sequenced_cavity(1000, kGhiaU1000, kGhiaV1000, 150);
  std::printf("  Re 1000, 128^2: max |u - Ghia| %.4f, max |v - Ghia| %.4f (lid = 1) at t = %.1f, %ld steps, %.1f s\n",
              r.u_error, r.v_error, r.t, r.steps, r.seconds);
  EXPECT_LT(r.u_error, 0.02);
  EXPECT_LT(r.v_error, 0.02);
}

}  // namespace
