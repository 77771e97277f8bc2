// The contact law as a plain struct on the host, and the restitution rule.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>

#include "dem/restitution.hpp"
#include "harness/exec_space.hpp"
#include "kernels/contact/contact_lanes.hpp"

using shoal::Vec3;
using shoal::contact::Model;

namespace {
shoal::contact::PairLaw hertz(double mu) {
  shoal::contact::PairLaw law;
  law.model = Model::hertz_mindlin;
  law.effective_modulus = 1e8;
  law.effective_shear = 4e7;
  law.friction = mu;
  law.finalize();
  return law;
}

// A normal impact integrated inside the test, independently of dem/restitution.cpp: classical
// RK4 on the relative motion of the pair with the kernel's own normal force (evaluate_contact,
// with the attraction allowed so that the force is the smooth raw sum of spring and dashpot),
// and the end of the contact located by bisection on the length of the last step. The contact
// ends where the overlap returns to zero (attraction allowed) or, with the default
// no-attraction rule, where the raw force reaches zero on the way out: past that point the
// clipped force is zero and the pair flies apart at that speed.
double integrated_restitution(const shoal::contact::PairLaw& law_in, double r_eff, double m_eff, bool attract,
                              double contact_time) {
  auto law = law_in;
  law.allow_attraction = 1;
  const double v0 = 0.5, dt = contact_time / 20000;
  auto force = [&](double delta, double v) {  // raw normal force (repulsive > 0)
    // Hertz's force and dashpot vanish at zero overlap (and its root is not defined below); the
    // linear law continues smoothly, so the stages that straddle the ends see the true force.
    if (delta <= 0 && law.model == Model::hertz_mindlin) return 0.0;
    Vec3 xi;
    return shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, Vec3{0, 0, 1}, Vec3{0, 0, v}, Vec3{}, xi, dt)
        .normal;
  };
  auto step = [&](double y, double v, double h, double& y1, double& v1) {
    const double k1y = v, k1v = -force(y, v) / m_eff;
    const double k2y = v + 0.5 * h * k1v, k2v = -force(y + 0.5 * h * k1y, k2y) / m_eff;
    const double k3y = v + 0.5 * h * k2v, k3v = -force(y + 0.5 * h * k2y, k3y) / m_eff;
    const double k4y = v + h * k3v, k4v = -force(y + h * k3y, k4y) / m_eff;
    y1 = y + h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y);
    v1 = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
  };
  // the event: the overlap (attraction) or the raw force on the way out (no attraction)
  auto ended = [&](double y, double v) { return attract ? y <= 0 : (v < 0 && (y <= 0 || force(y, v) <= 0)); };
  double y = 0, v = v0;
  for (int n = 0; n < 10 * 20000; ++n) {
    double y1, v1;
    step(y, v, dt, y1, v1);
    if (n > 0 && ended(y1, v1)) {
      double lo = 0, hi = dt;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        step(y, v, mid, y1, v1);
        (ended(y1, v1) ? hi : lo) = mid;
      }
      step(y, v, hi, y1, v1);
      return -v1 / v0;
    }
    y = y1;
    v = v1;
  }
  return -1;
}

shoal::contact::PairLaw linear_law(double gamma) {
  shoal::contact::PairLaw law;
  law.model = Model::linear;
  law.linear_normal_stiffness = 1e4;
  law.linear_tangential_stiffness = 2e3;
  law.damping_gamma = gamma;
  law.finalize();
  return law;
}

// Linear spring-dashpot with c = gamma sqrt(m k): the damping ratio is zeta = gamma / 2, and
// with the attraction allowed the restitution is exp(-pi zeta / sqrt(1 - zeta^2)), the
// logarithmic decrement of the damped oscillator over its half period (e.g. Schwager &
// Poeschel, Granular Matter 9, 465 (2007), eq. 4). With the force clipped at zero the contact
// ends early, at omega_d t* = pi - atan2(2 zeta, (1 - 2 zeta^2) / omega_d), where y + 2 zeta y'
// = 0 for y = exp(-zeta t) sin(omega_d t) / omega_d (the same paper, section 3), and the
// restitution is the speed there. Both closed forms are written here from the solution of the
// oscillator; 1e-6 is the accuracy asked of the host's inversion (restitution.hpp: ~1e-9).
double linear_restitution_attracting(double zeta) { return std::exp(-M_PI * zeta / std::sqrt(1 - zeta * zeta)); }
double linear_restitution_clipped(double zeta) {
  const double wd = std::sqrt(1 - zeta * zeta);
  const double theta = M_PI - std::atan2(2 * zeta, (1 - 2 * zeta * zeta) / wd);
  const double t = theta / wd;
  return -std::exp(-zeta * t) * (std::cos(theta) - zeta / wd * std::sin(theta));
}
}  // namespace

TEST(Restitution, LinearDashpotMatchesTheClosedForms) {
  const double m_eff = 1e-6, r_eff = 5e-4;
  for (double zeta : {0.02, 0.1, 0.3, 0.5, 0.7}) {
    const double gamma = 2 * zeta;
    const auto law = linear_law(gamma);
    const double tc = shoal::contact::linear_contact_time(m_eff, law.linear_normal_stiffness, gamma);
    const double e_attract = linear_restitution_attracting(zeta), e_clip = linear_restitution_clipped(zeta);
    EXPECT_GT(e_clip, e_attract);  // clipping removes the pull at the end: less loss
    // the kernel's force, integrated here
    const double kernel_attract = integrated_restitution(law, r_eff, m_eff, true, tc);
    const double kernel_clip = integrated_restitution(law, r_eff, m_eff, false, tc);
    EXPECT_NEAR(kernel_attract, e_attract, 1e-6) << "zeta " << zeta;
    EXPECT_NEAR(kernel_clip, e_clip, 1e-6) << "zeta " << zeta;
    // the host's forward model, which the scenes' damping is inverted from
    const double host_attract = shoal::dem::realised_restitution(Model::linear, gamma, true);
    const double host_clip = shoal::dem::realised_restitution(Model::linear, gamma, false);
    EXPECT_NEAR(host_attract, e_attract, 1e-6) << "zeta " << zeta;
    EXPECT_NEAR(host_clip, e_clip, 1e-6) << "zeta " << zeta;
    std::printf("[measured] linear zeta %.2f: e %.8f (attracting), %.8f (clipped); |kernel - closed form| %.1e, %.1e; "
                "|host - closed form| %.1e, %.1e\n",
                zeta, e_attract, e_clip, std::fabs(kernel_attract - e_attract), std::fabs(kernel_clip - e_clip),
                std::fabs(host_attract - e_attract), std::fabs(host_clip - e_clip));
  }
  for (double e : {0.05, 0.3, 0.6, 0.9, 0.99}) {
    // the closed form's inverse, zeta = |ln e| / sqrt(pi^2 + ln^2 e), is MFiX's and Tsuji's gamma / 2
    const double l = std::fabs(std::log(e)), zeta = l / std::sqrt(M_PI * M_PI + l * l);
    EXPECT_NEAR(shoal::dem::damping_gamma_mfix(Model::linear, e), 2 * zeta, 1e-14);
    EXPECT_NEAR(shoal::dem::damping_gamma_tsuji(Model::linear, e), 2 * zeta, 1e-14);
    EXPECT_NEAR(shoal::dem::damping_gamma_exact(Model::linear, e, true), 2 * zeta, 1e-6 * zeta) << "e " << e;
  }
  // the default rule, clipped: its gamma realises e in the closed form (underdamped: the clipped
  // law reaches e = 0.137 at zeta = 0.99, so e = 0.05 would need an overdamped contact)
  for (double e : {0.2, 0.3, 0.6, 0.9, 0.99}) {
    const double g = shoal::dem::damping_gamma_exact(Model::linear, e);
    ASSERT_LT(0.5 * g, 1.0);
    EXPECT_NEAR(linear_restitution_clipped(0.5 * g), e, 1e-6) << "e " << e;
  }
}

// Hertz with c = gamma sqrt(m S_n) has no closed form: the restitution of the exact rule's
// gamma is measured by the integration above, with the kernel's Hertz force.
TEST(Restitution, HertzExactRuleRealisesTheRequestedRestitution) {
  const double m_eff = 1e-6, r_eff = 5e-4, v0 = 0.5;
  for (bool attract : {false, true})
    for (double e : {0.05, 0.2, 0.5, 0.9, 0.99}) {
      auto law = hertz(0.5);
      law.damping_gamma = shoal::dem::damping_gamma_exact(Model::hertz_mindlin, e, attract);
      const double tc = shoal::contact::hertz_contact_time(m_eff, r_eff, law.effective_modulus, v0);
      const double realised = integrated_restitution(law, r_eff, m_eff, attract, tc);
      EXPECT_NEAR(realised, e, 1e-6) << "e " << e << (attract ? " attracting" : " clipped");
      std::printf("[measured] Hertz e %.2f %s: gamma %.6f, integrated e - e = %.1e\n", e,
                  attract ? "attracting" : "clipped", law.damping_gamma, realised - e);
    }
  EXPECT_EQ(shoal::dem::damping_gamma_exact(Model::hertz_mindlin, 1.0), 0.0);
  EXPECT_NEAR(shoal::dem::realised_restitution(Model::hertz_mindlin, 0.0), 1.0, 1e-6);
  // MFiX's eta_n is the linear spring's formula applied to Hertz with its attracting dashpot: the
  // realised restitution (integrated here) differs from the input: measured 0.5396 for e = 0.5
  // and 0.9101 for e = 0.9 (the rule ignores the Hertz spring's nonlinearity); the host's
  // forward model agrees to 1e-6.
  for (double e : {0.5, 0.9}) {
    auto law = hertz(0.5);
    law.damping_gamma = shoal::dem::damping_gamma_mfix(Model::hertz_mindlin, e);
    const double tc = shoal::contact::hertz_contact_time(m_eff, r_eff, law.effective_modulus, v0);
    const double realised = integrated_restitution(law, r_eff, m_eff, true, tc);
    EXPECT_NEAR(shoal::dem::realised_restitution(Model::hertz_mindlin, law.damping_gamma, true), realised, 1e-6);
    EXPECT_GT(realised, e + 0.005) << "e " << e;
    std::printf("[measured] MFiX rule, Hertz: e %.2f realises %.6f\n", e, realised);
  }
  // The Tsuji constant is a fit, not the exact inverse: with the clip it rebounds higher than asked
  // for a damped impact (the pull at the end of the contact is gone).
  for (double e : {0.3, 0.6, 0.9}) {
    auto law = hertz(0.5);
    law.damping_gamma = shoal::dem::damping_gamma_tsuji(Model::hertz_mindlin, e);
    const double tc = shoal::contact::hertz_contact_time(m_eff, r_eff, law.effective_modulus, v0);
    EXPECT_GT(integrated_restitution(law, r_eff, m_eff, false, tc), e) << "e " << e;
  }
}

TEST(ContactLaw, HertzNormalForceAndNoAttraction) {
  const auto law = hertz(0.5);
  Vec3 xi;
  const double delta = 1e-5, r = 1e-3;
  auto c = shoal::contact::evaluate_contact(law, delta, r, 1e-5, Vec3{0, 0, 1}, Vec3{}, Vec3{}, xi, 1e-6);
  EXPECT_NEAR(c.normal, 4.0 / 3.0 * 1e8 * std::sqrt(r) * std::pow(delta, 1.5), 1e-12);
  EXPECT_NEAR(c.force.z, -c.normal, 1e-15);  // pushes i away from its partner (+z)
  auto damped = law;
  damped.damping_gamma = 5.0;
  // Separating fast: the dashpot would pull; the law clips the force to zero.
  c = shoal::contact::evaluate_contact(damped, delta, r, 1e-5, Vec3{0, 0, 1}, Vec3{0, 0, -10}, Vec3{}, xi, 1e-6);
  EXPECT_EQ(c.normal, 0.0);
}

TEST(ContactLaw, TangentialSpringRotatesWithTheContactAndSlidesAtTheCap) {
  const auto law = hertz(0.3);
  const double delta = 1e-5, r = 1e-3;
  // A spring left from a previous step, out of the current tangent plane.
  Vec3 xi{1e-7, 0, 1e-7};
  const double before = shoal::norm(xi);
  auto c = shoal::contact::evaluate_contact(law, delta, r, 1e-5, Vec3{0, 0, 1}, Vec3{}, Vec3{}, xi, 1e-6);
  EXPECT_NEAR(shoal::dot(xi, Vec3{0, 0, 1}), 0.0, 1e-20);
  EXPECT_NEAR(shoal::norm(xi), before, 1e-18);
  EXPECT_LT(shoal::norm(c.tangential), law.friction * c.normal);  // still sticking
  // A large slip: the force sits on the Coulomb cone and the spring matches it.
  Vec3 xi2{};
  c = shoal::contact::evaluate_contact(law, delta, r, 1e-5, Vec3{0, 0, 1}, Vec3{100, 0, 0}, Vec3{}, xi2, 1e-6);
  EXPECT_NEAR(shoal::norm(c.tangential), law.friction * c.normal, 1e-12 * c.normal);
  EXPECT_LT(c.tangential.x, 0.0);  // opposes the slip
  const double kt = law.tangential_stiffness(delta, r);
  EXPECT_NEAR(kt * shoal::norm(xi2), law.friction * c.normal, 1e-9 * c.normal);
}

TEST(ContactLaw, RollingResistanceOffByDefaultAndOpposesRolling) {
  auto law = hertz(0.5);
  Vec3 xi;
  auto c = shoal::contact::evaluate_contact(law, 1e-5, 1e-3, 1e-5, Vec3{0, 0, 1}, Vec3{}, Vec3{0, 5, 0}, xi, 1e-6);
  EXPECT_EQ(shoal::norm(c.rolling_torque), 0.0);
  law.rolling_friction = 0.1;
  xi = Vec3{};
  c = shoal::contact::evaluate_contact(law, 1e-5, 1e-3, 1e-5, Vec3{0, 0, 1}, Vec3{}, Vec3{0, 5, 0}, xi, 1e-6);
  EXPECT_NEAR(c.rolling_torque.y, -0.1 * 1e-3 * c.normal, 1e-15);
}

// A loaded pair spinning slowly, integrated in time on the relative spin alone
// (I* dw/dt = torque): the constant torque mu_r R* F_n reverses the spin every step once
// |w| < torque dt / I* (bang-bang chatter of that amplitude, which never decays), the
// rolling_spin_limit alpha makes it decay geometrically by (1 - alpha) without a reversal,
// and above the chatter band both give the same constant torque.
TEST(ContactLaw, RollingSpinLimitStopsTheConstantTorqueChatter) {
  auto law = hertz(0.5);
  law.rolling_friction = 1.0;
  const double delta = 1e-5, r_eff = 2.5e-4, m_eff = 6.5e-7, i_eff = 0.4 * m_eff * 4 * r_eff * r_eff, dt = 1e-7;
  Vec3 xi;
  const double torque_max = law.rolling_friction * r_eff *
      shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, Vec3{0, 0, 1}, Vec3{}, Vec3{0, 1, 0}, xi, dt).normal;
  const double band = torque_max * dt / i_eff;  // spin change of one step at the full torque
  ASSERT_GT(band, 1.0);                          // rad/s: the regime of the loaded specimen
  for (double alpha : {0.0, 0.25, 1.0}) {
    law.rolling_spin_limit = alpha;
    // Fast spin: the full constant torque either way.
    xi = Vec3{};
    auto c = shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, Vec3{0, 0, 1}, Vec3{}, Vec3{0, 100 * band, 0},
                                              xi, dt, i_eff);
    EXPECT_NEAR(c.rolling_torque.y, -torque_max, 1e-12 * torque_max) << "alpha " << alpha;
    // Slow spin, 200 steps.
    double w = 0.3 * band;
    int reversals = 0;
    for (int step = 0; step < 200; ++step) {
      xi = Vec3{};
      c = shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, Vec3{0, 0, 1}, Vec3{}, Vec3{0, w, 0}, xi, dt,
                                           i_eff);
      EXPECT_LE(std::fabs(c.rolling_torque.y), torque_max * (1 + 1e-12));
      const double w_new = w + dt * c.rolling_torque.y / i_eff;
      if (w_new * w < 0) ++reversals;
      w = w_new;
    }
    if (alpha == 0.0) {
      EXPECT_GT(reversals, 100) << "the constant torque chatters";
      EXPECT_GT(std::fabs(w), 0.1 * band);
    } else {
      EXPECT_EQ(reversals, 0) << "alpha " << alpha;
      EXPECT_LT(std::fabs(w), 1e-20 + 0.3 * band * std::pow(1 - alpha, 200) * (1 + 1e-9)) << "alpha " << alpha;
    }
  }
}

// A loaded pair whose relative rotation is driven by an external torque T (I* dw/dt = T +
// rolling torque), integrated step by step. Below the cap mu_r R* F_n the rolling spring
// holds: the spin dies out and the rotation settles at T / k_r (a static torque, no creep),
// where the spin-limited constant torque creeps at the steady spin T dt / (alpha I*). Above
// the cap the spring rolls at the constant-torque rate (T - cap) / I*.
TEST(ContactLaw, RollingSpringHoldsAStaticTorqueAndRollsAboveTheCap) {
  auto law = hertz(0.5);
  law.rolling_friction = 1.0;
  law.damping_gamma = shoal::dem::damping_gamma_exact(Model::hertz_mindlin, 0.2);
  const double delta = 1e-5, r_eff = 2.5e-4, m_eff = 6.5e-7, i_eff = 0.4 * m_eff * 4 * r_eff * r_eff, dt = 1e-7;
  const Vec3 n{0, 0, 1};
  Vec3 xi;
  const auto probe = shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, n, Vec3{}, Vec3{}, xi, dt);
  const double cap = law.rolling_friction * r_eff * probe.normal;
  double s_n = 0, f = 0;
  law.normal_elastic(delta, r_eff, f, s_n);
  const double k_r = 2.25 * r_eff * r_eff * s_n;  // mu_r = 1
  // Returns the relative spin after `steps` and the accumulated rotation.
  auto drive = [&](shoal::contact::PairLaw l, double torque, int steps, double& angle) {
    Vec3 theta{}, spring{};
    double w = 0;
    angle = 0;
    for (int s = 0; s < steps; ++s) {
      spring = Vec3{};
      const auto c = shoal::contact::evaluate_contact(l, delta, r_eff, m_eff, n, Vec3{}, Vec3{0, w, 0}, spring, dt,
                                                      i_eff, l.rolling_spring ? &theta : nullptr);
      EXPECT_LE(shoal::norm(c.rolling_torque), cap * (1 + 1e-12));
      w += dt * (torque + c.rolling_torque.y) / i_eff;
      angle += dt * w;
    }
    return w;
  };
  auto spring_law = law;
  spring_law.rolling_spring = 1;
  const double period = 2 * M_PI * std::sqrt(i_eff / k_r) / dt;  // steps
  ASSERT_GT(period, 50.0);                                        // resolved by the step
  const int steps = static_cast<int>(20 * period);
  double angle = 0;
  const double w_held = drive(spring_law, 0.5 * cap, steps, angle);
  EXPECT_LT(std::fabs(w_held), 1e-6 * 0.5 * cap / k_r / dt) << "the spring should come to rest";
  EXPECT_NEAR(angle, 0.5 * cap / k_r, 1e-3 * 0.5 * cap / k_r) << "settles at T / k_r";
  auto limited = law;
  limited.rolling_spin_limit = 0.25;
  double creep = 0;
  const double w_creep = drive(limited, 0.5 * cap, steps, creep);
  EXPECT_NEAR(w_creep, 0.5 * cap * dt / (0.25 * i_eff), 1e-6 * std::fabs(w_creep)) << "spin limit: steady creep";
  // ... and its rotation grows without bound (about w_creep t), the spring's stays at T / k_r.
  EXPECT_NEAR(creep, w_creep * steps * dt, 0.05 * std::fabs(w_creep * steps * dt));
  EXPECT_GT(std::fabs(creep), 5 * std::fabs(angle));
  // Above the cap: rolls, with the constant torque's rate once the spring is on its cap.
  const double w_roll = drive(spring_law, 1.5 * cap, steps, angle);
  const double w_const = drive(law, 1.5 * cap, steps, creep);
  EXPECT_NEAR(w_roll, 0.5 * cap * steps * dt / i_eff, 0.05 * 0.5 * cap * steps * dt / i_eff);
  EXPECT_NEAR(w_roll, w_const, 0.05 * std::fabs(w_const));
  // No rolling resistance: no torque, the spring is released.
  auto off = spring_law;
  off.rolling_friction = 0;
  Vec3 theta{1e-3, 0, 0};
  xi = Vec3{};
  const auto c = shoal::contact::evaluate_contact(off, delta, r_eff, m_eff, n, Vec3{}, Vec3{0, 5, 0}, xi, dt, i_eff, &theta);
  EXPECT_EQ(shoal::norm(c.rolling_torque), 0.0);
  EXPECT_EQ(shoal::norm(theta), 0.0);
}

// contact::ContactLanes (the host rows' host_lanes-at-a-time Hertz-Mindlin evaluation) against
// evaluate_contact pair by pair: random overlapping pairs, springs that stick, slide or are
// empty, approaching and separating pairs (the normal force clipped at zero), with and without
// the dashpot's attraction. Both run the same contact_core, the lanes in a SIMD loop, where
// the compiler may contract multiply-adds into FMAs differently from the scalar call: with
// g++ 12 -O3 -march=native the two agree to the bit in unit_openmp and differ in the last
// bits of 3 219 of 38 400 components in unit_serial (the same source in another translation
// unit), so round-off is allowed (1e-12 relative) and the count is printed.
TEST(ContactLanes, MatchTheScalarLaw) {
  constexpr int W = shoal::contact::host_lanes;  // the width of the host rows
  std::uint64_t state = 12345;
  auto uniform = [&state](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * double(state >> 11) / double(1ULL << 53);
  };
  int sliding = 0, sticking = 0, released = 0, empty = 0, differ = 0;
  for (int attraction = 0; attraction < 2; ++attraction) {
    auto law = hertz(0.5);
    law.damping_gamma = 0.8;
    law.allow_attraction = attraction;
    for (int batch = 0; batch < 400; ++batch) {
      shoal::contact::ContactLanes<W> c;
      Vec3 d[W], vij[W], u[W], xi[W];
      for (int l = 0; l < W; ++l) {
        c.ri[l] = uniform(4e-4, 6e-4);
        c.rj[l] = uniform(4e-4, 6e-4);
        c.mi[l] = 2500 * 4.18879 * c.ri[l] * c.ri[l] * c.ri[l];
        c.mj[l] = 2500 * 4.18879 * c.rj[l] * c.rj[l] * c.rj[l];
        const Vec3 dir{uniform(-1, 1), uniform(-1, 1), uniform(-1, 1)};
        const double dist = (c.ri[l] + c.rj[l]) * (1 - std::exp(uniform(std::log(1e-6), std::log(2e-2))));
        d[l] = (dist / shoal::norm(dir)) * dir;
        vij[l] = {uniform(-0.5, 0.5), uniform(-0.5, 0.5), uniform(-0.5, 0.5)};
        u[l] = {uniform(-1e-3, 1e-3), uniform(-1e-3, 1e-3), uniform(-1e-3, 1e-3)};
        const double s = (batch % 4 == 0) ? 0.0 : uniform(0, 3e-6);  // an empty spring, or up to past the cap
        xi[l] = {s * uniform(-1, 1), s * uniform(-1, 1), s * uniform(-1, 1)};
        if (batch % 2 == 1) {  // as in a running contact: nearly in the tangent plane (the series branch)
          const Vec3 nn = (1.0 / shoal::norm(d[l])) * d[l];
          xi[l] = xi[l] - (shoal::dot(xi[l], nn) * (1 - uniform(0, 5e-3))) * nn;
        }
        c.dx[l] = d[l].x; c.dy[l] = d[l].y; c.dz[l] = d[l].z; c.dist2[l] = shoal::norm2(d[l]);
        c.vx[l] = vij[l].x; c.vy[l] = vij[l].y; c.vz[l] = vij[l].z;
        c.ux[l] = u[l].x; c.uy[l] = u[l].y; c.uz[l] = u[l].z;
        c.sx[l] = xi[l].x; c.sy[l] = xi[l].y; c.sz[l] = xi[l].z;
      }
      const double dt = 1e-6;
      c.evaluate(law, dt);
      for (int l = 0; l < W; ++l) {
        // pair_force's geometry, then the scalar law
        const double dist = std::sqrt(c.dist2[l]);
        const Vec3 n = (1.0 / dist) * d[l];
        const double delta = c.ri[l] + c.rj[l] - dist;
        const double r_sum = c.ri[l] + c.rj[l], m_sum = c.mi[l] + c.mj[l], inv = 1.0 / (r_sum * m_sum);
        const double r_eff = c.ri[l] * c.rj[l] * m_sum * inv, m_eff = c.mi[l] * c.mj[l] * r_sum * inv;
        const Vec3 v_rel = vij[l] + shoal::cross(u[l], n);
        Vec3 spring = xi[l];
        const auto s = shoal::contact::evaluate_contact(law, delta, r_eff, m_eff, n, v_rel, Vec3{}, spring, dt);
        const double fscale = shoal::norm(s.force) + 1e-30, sscale = shoal::norm(spring) + 1e-30;
        const Vec3 f{c.fx[l], c.fy[l], c.fz[l]}, sl{c.sx[l], c.sy[l], c.sz[l]};
        EXPECT_LT(shoal::norm(f - s.force), 1e-12 * fscale) << "batch " << batch << " lane " << l;
        EXPECT_LT(shoal::norm(sl - spring), 1e-12 * sscale) << "batch " << batch << " lane " << l;
        const Vec3 ti = shoal::cross(c.ri[l] * n, s.tangential), tj = shoal::cross(c.rj[l] * n, s.tangential);
        EXPECT_LT(shoal::norm(Vec3{c.tix[l], c.tiy[l], c.tiz[l]} - ti), 1e-12 * (shoal::norm(ti) + 1e-30));
        EXPECT_LT(shoal::norm(Vec3{c.tjx[l], c.tjy[l], c.tjz[l]} - tj), 1e-12 * (shoal::norm(tj) + 1e-30));
        EXPECT_NEAR(c.delta[l], delta, 1e-15 * delta + 1e-20);
        differ += (f.x != s.force.x) + (f.y != s.force.y) + (f.z != s.force.z) + (sl.x != spring.x) +
                  (sl.y != spring.y) + (sl.z != spring.z);
        const double ft = shoal::norm(s.tangential);
        if (shoal::norm2(xi[l]) == 0) ++empty;
        if (s.normal == 0) ++released;
        else if (ft > 0.999999 * law.friction * std::fabs(s.normal)) ++sliding;
        else ++sticking;
      }
    }
  }
  // every branch of the law was taken, in a good share of the pairs
  EXPECT_GT(sliding, 200);
  EXPECT_GT(sticking, 200);
  EXPECT_GT(released, 50);
  EXPECT_GT(empty, 200);
  std::printf("[measured] lanes vs scalar: %d sliding, %d sticking, %d released, %d empty springs; %d of %d force "
              "and spring components differ in any bit\n",
              sliding, sticking, released, empty, differ, 2 * 400 * W * 6);
}
