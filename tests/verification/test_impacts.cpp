// Binary impacts against theory, in the spirit of Chung & Ooi (2011),
// "Benchmark tests for verifying DEM codes at particle impact level":
// elastic normal impacts (Hertz contact time and largest overlap), damped
// normal impacts (realised restitution) and oblique impacts with friction.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "dem/dem_system.hpp"
#include "dem/pair_laws.hpp"
#include "dem/restitution.hpp"
#include "harness/exec_space.hpp"
#include "harness/scenes.hpp"
#include "kernels/contact/contact_law.hpp"

namespace {

using shoal::test::ExecSpace;
using System = shoal::dem::DemSystem<ExecSpace>;

constexpr double kRadius = 0.01;   // m
constexpr double kDensity = 2800;  // kg/m^3 (glass-like)
constexpr double kModulus = 4.8e10;
constexpr double kPoisson = 0.2;

shoal::test::SceneText base(double restitution, double friction, double v, bool walls) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.2, 0.2, 0.2]";
  t.walls = walls;
  t.diameter = 2 * kRadius;
  t.density = kDensity;
  t.youngs_modulus = kModulus;
  t.poisson_ratio = kPoisson;
  t.restitution = restitution;
  t.friction = friction;
  t.impact_velocity = v;
  t.dt_factor = 1000;  // resolves the contact to 0.1% of its duration
  return t;
}

struct ImpactRecord {
  double contact_time = 0, max_overlap = 0;
  shoal::dem::HostParticles after;
};

/// Steps until the grains have touched and separated; overlap(x, r) gives the
/// overlap of the recorded pair from host copies of positions and radii.
/// Contact start and end are interpolated between steps.
template <class Overlap>
ImpactRecord run_impact(System& sys, Overlap overlap) {
  ImpactRecord rec;
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sys.particles().x);
  const auto r = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), sys.particles().radius);
  double previous = overlap(x, r);
  double t_start = -1;
  for (int s = 0; s < 200000; ++s) {
    const double t0 = sys.time();
    sys.step();
    Kokkos::deep_copy(x, sys.particles().x);
    const double now = overlap(x, r);
    rec.max_overlap = std::max(rec.max_overlap, now);
    if (previous <= 0 && now > 0) t_start = t0 + (sys.time() - t0) * (-previous) / (now - previous);
    if (t_start >= 0 && previous > 0 && now <= 0) {
      const double t_end = t0 + (sys.time() - t0) * previous / (previous - now);
      rec.contact_time = t_end - t_start;
      rec.after = sys.to_host();
      return rec;
    }
    previous = now;
  }
  ADD_FAILURE() << "impact did not end";
  return rec;
}

const auto pair_overlap = [](const auto& x, const auto& r) {
  const double dx = x(1, 0) - x(0, 0), dy = x(1, 1) - x(0, 1), dz = x(1, 2) - x(0, 2);
  return r(0) + r(1) - std::sqrt(dx * dx + dy * dy + dz * dz);
};

const auto floor_overlap = [](const auto& x, const auto& r) { return r(0) - x(0, 1); };

double effective_modulus(double e1, double n1, double e2, double n2) {
  return 1.0 / ((1 - n1 * n1) / e1 + (1 - n2 * n2) / e2);
}

}  // namespace

TEST(ChungOoi, ElasticSphereSphereMatchesHertz) {
  for (double v : {0.1, 1.0, 10.0}) {
    const auto scene = base(1.0, 0.0, v, false).scene();
    shoal::dem::HostParticles h;
    const double gap = 0.05 * kRadius;
    shoal::test::add_grain(h, 0.1 - kRadius - gap, 0.1, 0.1, kRadius, 0.5 * v);
    shoal::test::add_grain(h, 0.1 + kRadius + gap, 0.1, 0.1, kRadius, -0.5 * v);
    System sys(scene, h);
    const ImpactRecord rec = run_impact(sys, pair_overlap);
    const double m = kDensity * 4.0 / 3.0 * M_PI * std::pow(kRadius, 3);
    const double e_star = effective_modulus(kModulus, kPoisson, kModulus, kPoisson);
    const double tc = shoal::contact::hertz_contact_time(0.5 * m, 0.5 * kRadius, e_star, v);
    const double dmax = shoal::contact::hertz_max_overlap(0.5 * m, 0.5 * kRadius, e_star, v);
    std::printf("[measured] sphere-sphere v = %g m/s: t_c/t_Hertz = %.5f, delta_max/delta_Hertz = %.5f\n", v,
                rec.contact_time / tc, rec.max_overlap / dmax);
    EXPECT_NEAR(rec.contact_time / tc, 1.0, 0.01) << "v = " << v;
    EXPECT_NEAR(rec.max_overlap / dmax, 1.0, 0.01) << "v = " << v;
    // Elastic: the grains swap velocities.
    EXPECT_NEAR(rec.after.velocity[0], -0.5 * v, 1e-3 * v);
    EXPECT_NEAR(rec.after.velocity[3], 0.5 * v, 1e-3 * v);
  }
}

TEST(ChungOoi, ElasticSphereWallMatchesHertz) {
  const double v = 0.2;
  const auto scene = base(1.0, 0.0, v, true).scene();
  shoal::dem::HostParticles h;
  shoal::test::add_grain(h, 0.1, 1.02 * kRadius, 0.1, kRadius, 0, -v, 0);
  System sys(scene, h);
  const ImpactRecord rec = run_impact(sys, floor_overlap);
  const double m = kDensity * 4.0 / 3.0 * M_PI * std::pow(kRadius, 3);
  const double e_star = effective_modulus(kModulus, kPoisson, kModulus, kPoisson);
  EXPECT_NEAR(rec.contact_time / shoal::contact::hertz_contact_time(m, kRadius, e_star, v), 1.0, 0.01);
  EXPECT_NEAR(rec.max_overlap / shoal::contact::hertz_max_overlap(m, kRadius, e_star, v), 1.0, 0.01);
  EXPECT_NEAR(rec.after.velocity[1], v, 1e-3 * v);
}

TEST(ChungOoi, DampedImpactsRealiseInputRestitution) {
  for (double e : {0.2, 0.5, 0.9}) {
    for (double v : {0.01, 0.1, 1.0}) {
      auto text = base(e, 0.0, v, true);
      text.dt_factor = 200;  // restitution converges faster than the contact time
      const auto scene = text.scene();
      shoal::dem::HostParticles h;
      shoal::test::add_grain(h, 0.1, 1.001 * kRadius, 0.1, kRadius, 0, -v, 0);
      System wall_sys(scene, h);
      const ImpactRecord wall = run_impact(wall_sys, floor_overlap);
      EXPECT_NEAR(wall.after.velocity[1] / v, e, 0.02 * e) << "wall, e = " << e << ", v = " << v;
      std::printf("[measured] e_input = %.2f v = %5.2f m/s: e_wall = %.4f", e, v, wall.after.velocity[1] / v);

      shoal::dem::HostParticles pair;
      shoal::test::add_grain(pair, 0.1 - 1.001 * kRadius, 0.1, 0.1, kRadius, 0.5 * v);
      shoal::test::add_grain(pair, 0.1 + 1.001 * kRadius, 0.1, 0.1, kRadius, -0.5 * v);
      System pair_sys(scene, pair);
      const ImpactRecord p = run_impact(pair_sys, pair_overlap);
      const double rebound = p.after.velocity[3] - p.after.velocity[0];
      EXPECT_NEAR(rebound / v, e, 0.02 * e) << "pair, e = " << e << ", v = " << v;
      std::printf(" e_pair = %.4f\n", rebound / v);
    }
  }
}

TEST(ChungOoi, ObliqueImpactsSlideAboveAndStickBelowTheTransition) {
  const double mu = 0.3, e = 0.5, vn = 0.5;
  // Normalised incidence psi = v_t / (mu (1 + e) v_n); a rigid sphere slides
  // through the whole impact for psi > 3.5 (rolling threshold 7/2).
  std::vector<double> ratios;
  const std::vector<double> psis{0.2, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 8.0};
  for (double psi : psis) {
    const double vt = psi * mu * (1 + e) * vn;
    const auto scene = base(e, mu, std::hypot(vn, vt), true).scene();
    shoal::dem::HostParticles h;
    shoal::test::add_grain(h, 0.05, 1.001 * kRadius, 0.1, kRadius, vt, -vn, 0);
    System sys(scene, h);
    const ImpactRecord rec = run_impact(sys, floor_overlap);
    const double vn_after = rec.after.velocity[1];
    const double vt_after = rec.after.velocity[0];
    const double wz_after = rec.after.angular_velocity[2];
    const double normal_impulse = vn_after + vn;  // per unit mass
    const double tangential_impulse = vt - vt_after;
    // Angular momentum about the contact point is conserved: v_t + (2/5) R w is invariant.
    EXPECT_NEAR(vt_after - 0.4 * kRadius * wz_after, vt, 1e-6 + 1e-3 * vt) << "psi = " << psi;
    std::printf("[measured] oblique psi = %.1f: J_t/(mu J_n) = %.4f, v_t'/v_t = %.4f, R w'/v_t = %.4f\n", psi,
                tangential_impulse / (mu * normal_impulse), vt_after / vt, kRadius * wz_after / vt);
    if (psi >= 4.0) {
      // Gross sliding: tangential impulse = mu * normal impulse.
      EXPECT_NEAR(tangential_impulse / (mu * normal_impulse), 1.0, 0.02) << "psi = " << psi;
      EXPECT_GT(vt_after + kRadius * wz_after, 0.0) << "still slipping at rebound, psi = " << psi;
    } else if (psi <= 1.0) {
      // Sticking (Maw, Barber & Fawcett 1976, Wear 38; the rigid-body limit of Chung & Ooi 2011,
      // test 6): a rigid sphere that ends the impact rolling has v_t' = (5/7) v_t, i.e.
      // J_t = (2/7) v_t and J_t / (mu J_n) = (2/7) psi. The tangential compliance of the Mindlin
      // spring makes the contact point oscillate during the impact, which moves the ratio off the
      // rigid value by a few percent (measured 0.053 against 0.057 at psi = 0.2); 10% bounds that.
      const double rigid = 2.0 / 7.0 * psi;
      EXPECT_NEAR(tangential_impulse / (mu * normal_impulse) / rigid, 1.0, 0.10) << "psi = " << psi;
    }
    ratios.push_back(tangential_impulse / (mu * normal_impulse));
  }
  // The tangential impulse grows with the incidence up to the Coulomb limit mu J_n (rigid body:
  // min((2/7) psi, 1)), and never exceeds it (the cap holds through the impact).
  for (std::size_t i = 0; i < ratios.size(); ++i) {
    EXPECT_LE(ratios[i], 1.0 + 1e-3) << "psi = " << psis[i];
    if (i > 0) EXPECT_GE(ratios[i], ratios[i - 1] - 1e-3) << "psi = " << psis[i];
  }
}
