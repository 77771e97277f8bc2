// Conservation and statics of many-grain systems.
#include <gtest/gtest.h>

#include "analysis/grain_stress.hpp"

#include <cmath>
#include <cstdio>
#include <random>

#include "analysis/coarse_grain.hpp"
#include "dem/dem_system.hpp"
#include "harness/exec_space.hpp"
#include "harness/scenes.hpp"

namespace {

using shoal::test::ExecSpace;
using System = shoal::dem::DemSystem<ExecSpace>;

shoal::dem::HostParticles gas(int per_axis, double box, double radius, double speed, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, speed);
  shoal::dem::HostParticles h;
  const double pitch = box / per_axis;
  for (int i = 0; i < per_axis; ++i)
    for (int j = 0; j < per_axis; ++j)
      for (int k = 0; k < per_axis; ++k)
        shoal::test::add_grain(h, (i + 0.5) * pitch, (j + 0.5) * pitch, (k + 0.5) * pitch,
                               radius * (0.9 + 0.2 * std::uniform_real_distribution<double>(0, 1)(rng)),
                               g(rng), g(rng), g(rng));
  return h;
}

/// Largest relative drift of total energy over `steps` steps.
double energy_drift(double dt_factor, long steps) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.03, 0.03, 0.03]";
  t.diameter = 0.005;
  t.youngs_modulus = 1e7;
  t.restitution = 1.0;
  t.friction = 0.0;
  t.dt_factor = dt_factor;
  t.impact_velocity = 2.0;  // about the fastest relative speed in this gas
  System sys(t.scene(), gas(4, 0.03, 0.0025, 0.5, 11));
  const double e0 = sys.diagnostics().total_energy();
  double drift = 0;
  long collisions_seen = 0;
  for (long s = 1; s <= steps; ++s) {
    sys.step();
    if (s % 200 == 0) {
      const auto d = sys.diagnostics();
      drift = std::max(drift, std::fabs(d.total_energy() - e0) / e0);
      collisions_seen += d.contacts;
    }
  }
  EXPECT_GT(collisions_seen, 20) << "the gas must actually collide";
  return drift;
}

}  // namespace

TEST(Energy, ElasticFrictionlessBoxConservesEnergy) {
  // e = 1, mu = 0, velocity Verlet; t_c is the Hertz contact time at 2 m/s
  // (the fast tail of the gas's relative speeds). 1e5 steps at dt = t_c/100.
  const double drift_100 = energy_drift(100, 100000);
  EXPECT_LT(drift_100, 1e-4);
  // Over the same simulated time a coarser step drifts more (Hertz's kink at
  // first touch makes the order below 2, so no rate is asserted).
  const double drift_50 = energy_drift(50, 50000);
  EXPECT_GT(drift_50, drift_100);
  std::printf("[measured] energy drift over the same time: dt = t_c/100 (1e5 steps) %.3e, dt = t_c/50 %.3e\n",
              drift_100, drift_50);
  RecordProperty("drift_dt_tc_1_100", std::to_string(drift_100));
  RecordProperty("drift_dt_tc_1_50", std::to_string(drift_50));
}

TEST(Statics, SettledBedBaseForceEqualsWeight) {
  // Periodic side boundaries: no side wall can carry weight (no Janssen effect).
  shoal::test::SceneText t;
  t.domain_hi = "[0.03, 0.1, 0.03]";
  t.periodic = "[true, false, true]";
  t.gravity = "[0.0, -9.81, 0.0]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  t.restitution = 0.2;
  t.friction = 0.5;
  t.impact_velocity = 0.5;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  shoal::dem::HostParticles h;
  for (int j = 0; j < 14; ++j)
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 6; ++k)
        shoal::test::add_grain(h, (i + 0.5) * 0.005 + 3e-4 * u(rng), 0.0025 + j * 0.005, (k + 0.5) * 0.005 + 3e-4 * u(rng),
                               0.002 * (1 + 0.1 * u(rng)));
  System sys(t.scene(), h);
  double weight = 0;
  for (double r : h.radius) weight += 2500 * 4.0 / 3.0 * M_PI * r * r * r * 9.81;
  const auto names = sys.wall_names();
  const auto floor_index = static_cast<std::size_t>(std::find(names.begin(), names.end(), "y_lo") - names.begin());
  ASSERT_LT(floor_index, names.size());
  // At rest: kinetic energy below 1e-7 of the work of lifting the bed by one grain diameter.
  const double at_rest = 1e-7 * weight * 0.004;
  shoal::dem::Diagnostics d;
  for (int s = 0; s < 200000; ++s) {
    sys.step();
    if (s % 1000 == 999) {
      d = sys.diagnostics();
      if (sys.time() > 0.2 && d.kinetic() < at_rest) break;
    }
  }
  EXPECT_LT(d.kinetic(), at_rest) << "bed did not settle";
  std::printf("[measured] settled bed of %zu grains: floor force / weight = %.5f (t = %.3f s)\n", h.size(),
              -d.wall_force[floor_index][1] / weight, sys.time());
  EXPECT_NEAR(-d.wall_force[floor_index][1] / weight, 1.0, 0.005);

  // Grain stress moments (Love-Weber): in equilibrium on a floor at y = 0 the virial gives
  // sum_i S_i,yy = -sum_i m_i g y_i exactly (contact points shared, the floor's at y = 0).
  const auto stress = shoal::analysis::grain_stress(sys);
  auto hs = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), stress);
  auto hx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sys.particles().x);
  double syy = 0, virial = 0;
  auto hr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sys.particles().radius);
  for (std::size_t i = 0; i < hr.extent(0); ++i) {
    syy += hs(i, 1);
    virial += 2500 * 4.0 / 3.0 * M_PI * std::pow(hr(i), 3) * 9.81 * hx(i, 1);
  }
  std::printf("[measured] settled bed virial: sum S_yy / (-sum m g y) = %.6f\n", -syy / virial);
  EXPECT_NEAR(-syy / virial, 1.0, 0.005);

  // Coarse-grained vertical stress in horizontal slabs about 2 d thick vs the overburden: the slab
  // average of (weight above the plane y) / area, grains cut by the plane by volume fraction.
  shoal::analysis::CgSettings cs;
  cs.bins = {1, 12, 1};  // slabs 8.3 mm: about 2 grain diameters
  cs.lo = {0, 0, 0};
  cs.hi = {0.03, 0.1, 0.03};
  cs.periodic = {true, false, true};
  shoal::analysis::CoarseGrainer<ExecSpace> cg(cs);
  cg.compute(sys.particles().x, sys.particles().v, sys.particles().radius, stress, 2500 * 4.0 / 3.0 * M_PI);
  const double area = 0.03 * 0.03, slab = 0.1 / 12;
  auto overburden = [&](double y) {
    double w = 0;
    for (std::size_t i = 0; i < hr.extent(0); ++i)
      w += 2500 * 4.0 / 3.0 * M_PI * std::pow(hr(i), 3) * 9.81 *
           (1 - shoal::analysis::sphere_fraction_below((y - hx(i, 1)) / hr(i)));
    return w / area;
  };
  const double base = overburden(0.0);
  int checked = 0;
  for (int b = 0; b < 12; ++b) {
    double expected = 0;
    for (int q = 0; q < 40; ++q) expected += overburden((b + (q + 0.5) / 40) * slab) / 40;
    if (expected < 0.25 * base) continue;  // the loose top of the bed: few grains, little stress
    const double measured = cg.value(b, shoal::analysis::kSyy);
    std::printf("[measured] slab %d (y = %.1f mm): sigma_yy %.2f Pa, overburden %.2f Pa, ratio %.4f\n", b,
                (b + 0.5) * slab * 1e3, measured, expected, measured / expected);
    EXPECT_NEAR(measured / expected, 1.0, 0.02) << "slab " << b;
    ++checked;
  }
  EXPECT_GE(checked, 2);
}
