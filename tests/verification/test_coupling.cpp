// Coupling kernels on every backend: deposited grain volume equals the grains'
// total (walls and periodic faces included), interpolation returns a uniform
// flow exactly, and grains in fluid at rest feel exactly their buoyancy.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "coupling/coupler.hpp"
#include "harness/exec_space.hpp"

namespace {

using shoal::test::ExecSpace;
using Fluid = shoal::cfd::FluidSolver<ExecSpace>;
using Coupler = shoal::coupling::Coupler<ExecSpace>;
using Particles = shoal::dem::ParticleSet<ExecSpace::memory_space>;
constexpr int G = shoal::cfd::ghost;

shoal::cfd::Grid grid() {
  shoal::cfd::Grid g;
  g.n = {6, 8, 4};
  g.h = {3e-3, 3e-3, 3e-3};
  g.bc[4].kind = g.bc[5].kind = shoal::cfd::FaceKind::periodic;
  return g;
}

Particles random_grains(int n, unsigned seed) {
  Particles p;
  p.allocate(n, 2500.0);
  auto x = Kokkos::create_mirror_view(p.x);
  auto r = Kokkos::create_mirror_view(p.radius);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0.5e-3, 17.5e-3), uy(0.5e-3, 23.5e-3), uz(0.0, 12e-3),
      ur(0.45e-3, 0.55e-3);
  for (int i = 0; i < n; ++i) {
    x(i, 0) = ux(rng);  // up to half a grain from the walls
    x(i, 1) = uy(rng);
    x(i, 2) = uz(rng);  // anywhere across the periodic axis
    r(i) = ur(rng);
  }
  Kokkos::deep_copy(p.x, x);
  Kokkos::deep_copy(p.radius, r);
  return p;
}

TEST(Coupling, DepositedVolumeEqualsTheGrainsVolumeForEveryKernel) {
  for (double width : {1.0, 2.0, 3.0}) {
    Fluid fluid(ExecSpace(), grid(), {});
    shoal::coupling::CouplingSettings cs;
    cs.kernel_width = width;
    Coupler coupler(ExecSpace(), fluid, cs);
    const Particles p = random_grains(300, 11);
    auto r = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.radius);
    double total = 0;
    for (int i = 0; i < 300; ++i) total += 4.0 / 3.0 * shoal::pi * r(i) * r(i) * r(i);
    const double deposited = coupler.deposit_volume(p, fluid);
    EXPECT_NEAR(deposited / total, 1.0, 1e-13) << "width " << width;
    EXPECT_EQ(coupler.clamped_cells(), 0);
    // ... and eps carries it: sum (1 - eps) V_cell = the grains' volume.
    auto eps = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), fluid.volume_fraction_next());
    double solid = 0;
    for (int i = G; i < G + 6; ++i)
      for (int j = G; j < G + 8; ++j)
        for (int k = G; k < G + 4; ++k) solid += (1 - eps(i, j, k)) * 27e-9;
    EXPECT_NEAR(solid / total, 1.0, 1e-12) << "width " << width;
  }
}

TEST(Coupling, UniformFlowIsInterpolatedExactlyAndRestGivesBuoyancy) {
  shoal::cfd::Grid g = grid();
  for (int f = 0; f < 4; ++f) g.bc[f].kind = shoal::cfd::FaceKind::slip;
  shoal::cfd::FluidSettings fs;
  fs.gravity = {0, -9.81, 0};
  Fluid fluid(ExecSpace(), g, fs);
  Coupler coupler(ExecSpace(), fluid, {});
  const Particles p = random_grains(200, 3);
  coupler.deposit_volume(p, fluid);
  Kokkos::View<double* [3], ExecSpace::memory_space> force("force", 200), uf("uf", 200);
  Kokkos::View<double*, ExecSpace::memory_space> drag("drag", 200);
  // Fluid at rest: the force is the buoyancy rho_f V g upwards, the fluid velocity zero.
  coupler.particle_forces(p, fluid, force, uf, drag);
  auto hf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), force);
  auto hr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.radius);
  auto hd = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), drag);
  for (int i = 0; i < 200; ++i) {
    const double volume = 4.0 / 3.0 * shoal::pi * hr(i) * hr(i) * hr(i);
    EXPECT_NEAR(hf(i, 1), 1000 * 9.81 * volume, 1e-12 * 1000 * 9.81 * volume);
    EXPECT_NEAR(hf(i, 0), 0.0, 1e-20);
    EXPECT_GT(hd(i), 0.0);
  }
  // A uniform stream along the periodic z axis (slip walls keep it uniform).
  fluid.set_velocity([](int axis, double, double, double) { return axis == 2 ? 0.25 : 0.0; });
  coupler.particle_forces(p, fluid, force, uf, drag);
  auto hu = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), uf);
  for (int i = 0; i < 200; ++i) {
    EXPECT_NEAR(hu(i, 2), 0.25, 1e-14);
    EXPECT_NEAR(hu(i, 0), 0.0, 1e-14);
    EXPECT_NEAR(hu(i, 1), 0.0, 1e-14);
  }
}

TEST(Coupling, ImplicitDragPullsTheFluidTowardTheGrainsWithoutOvershoot) {
  // Fluid at rest, grains "moving" at 0.1 m/s along z in a periodic column: with a huge
  // drag coefficient the implicit update takes the fluid to the grains' velocity, never past it.
  shoal::cfd::Grid g = grid();
  for (int f = 0; f < 4; ++f) g.bc[f].kind = shoal::cfd::FaceKind::slip;
  Fluid fluid(ExecSpace(), g, {});
  fluid.enable_drag();
  for (int d = 0; d < 3; ++d) {
    Kokkos::deep_copy(fluid.drag_coefficient(d), 1e9);
    Kokkos::deep_copy(fluid.drag_target(d), d == 2 ? 1e9 * 0.1 : 0.0);
  }
  fluid.step(1e-3);
  auto w = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), fluid.velocity(2));
  for (int i = G; i < G + 6; ++i)
    for (int j = G; j < G + 8; ++j) {
      // beta dt / rho = 1000: the implicit stages leave a gap of order 0.1 / 1000, from below.
      EXPECT_LE(w(i, j, G), 0.1 + 1e-12);
      EXPECT_NEAR(w(i, j, G), 0.1, 2e-4);
    }
}

}  // namespace
