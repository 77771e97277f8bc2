// Walls and gates: a column held by a gate, released instantly or by a gate
// lifted at finite speed; the integrators on free fall.
#include <gtest/gtest.h>

#include "analysis/deposit.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "dem/dem_system.hpp"
#include "harness/exec_space.hpp"
#include "harness/scenes.hpp"

namespace {

using shoal::test::ExecSpace;
using System = shoal::dem::DemSystem<ExecSpace>;

constexpr double kR = 0.002, kGate = 0.03;

shoal::test::SceneText gated(const std::string& gate_keys) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.15, 0.1, 0.012]";
  t.gravity = "[0.0, -9.81, 0.0]";
  t.diameter = 2 * kR;
  t.youngs_modulus = 1e6;
  t.restitution = 0.3;
  t.friction = 0.5;
  t.impact_velocity = 1.0;
  t.extra = "[[wall]]\nname = \"gate\"\nkind = \"plate\"\naxis = \"x\"\nposition = " + std::to_string(kGate) +
            "\nlo = [0.0, 0.0, 0.0]\nhi = [0.15, 0.1, 0.012]\nopen_time = 0.05\n" + gate_keys;
  return t;
}

shoal::dem::HostParticles column() {
  shoal::dem::HostParticles h;
  for (int j = 0; j < 12; ++j)
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 2; ++k)
        shoal::test::add_grain(h, kR * 1.05 + i * 2.1 * kR + (j % 2) * 0.2 * kR, kR * 1.05 + j * 2.1 * kR,
                               kR * 1.2 + k * 2.2 * kR, kR);
  return h;
}

std::size_t wall_index(System& sys, const std::string& name) {
  const auto& names = sys.wall_names();
  return static_cast<std::size_t>(std::find(names.begin(), names.end(), name) - names.begin());
}

std::size_t gate_index(System& sys) { return wall_index(sys, "gate"); }

/// How many position and velocity components of two systems' grains differ (0: the same bits).
std::size_t differing_values(System& a_sys, System& b_sys) {
  const auto a = a_sys.to_host(), b = b_sys.to_host();
  if (a.size() != b.size()) return std::max(a.position.size(), b.position.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.position.size(); ++i)
    differ += (a.position[i] != b.position[i] || a.velocity[i] != b.velocity[i]) ? 1 : 0;
  return differ;
}

}  // namespace

TEST(Gate, HoldsTheColumnThenReleasesItInstantly) {
  System sys(gated("open_mode = \"remove\"\n").scene(), column());
  const std::size_t g = gate_index(sys);
  ASSERT_LT(g, sys.wall_names().size());
  while (sys.time() < 0.049) sys.step();
  auto d = sys.diagnostics();
  auto h = sys.to_host();
  double x_max = 0;
  for (std::size_t i = 0; i < h.size(); ++i) x_max = std::max(x_max, h.position[3 * i]);
  EXPECT_LT(x_max, kGate - 0.9 * kR) << "a grain passed the closed gate";
  EXPECT_GT(d.wall_force[g][0], 0.0) << "the column must push on the gate";
  while (sys.time() < 0.2) sys.step();
  d = sys.diagnostics();
  h = sys.to_host();
  std::size_t beyond = 0;
  for (std::size_t i = 0; i < h.size(); ++i) beyond += h.position[3 * i] > kGate + kR ? 1 : 0;
  EXPECT_GT(beyond, h.size() / 10) << "the column did not collapse through the opened gate";
  EXPECT_EQ(d.wall_force[g][0], 0.0);
  EXPECT_EQ(h.size(), column().size());
}

TEST(Gate, LiftedAtFiniteSpeedLetsGrainsOutUnderneath) {
  const double lift = 0.1;  // m/s
  System sys(gated("open_mode = \"move\"\nopen_velocity = [0.0, 0.1, 0.0]\n").scene(), column());
  std::size_t beyond = 0;
  while (sys.time() < 0.25) {
    for (int s = 0; s < 50; ++s) sys.step();
    const double bottom = lift * std::max(0.0, sys.time() - 0.05);  // gate's lower edge
    const auto h = sys.to_host();
    beyond = 0;
    for (std::size_t i = 0; i < h.size(); ++i)
      if (h.position[3 * i] > kGate + kR) {
        ++beyond;
        EXPECT_LT(h.position[3 * i + 1], bottom + kR) << "a grain crossed above the gate's lower edge at t = "
                                                      << sys.time();
      }
  }
  EXPECT_GT(beyond, 5u) << "grains must flow out under the lifted gate";
}

/// The wall pass without culling: every grain tests every wall.
static System::PassStrategy every_wall() {
  System::PassStrategy s;
  s.cull_walls = false;
  return s;
}

TEST(Gate, WallCullingChangesNothing) {
  // The wall pass skips static walls far from a grain's list-build position (and tests moving
  // walls always): the same state to the last bit as testing every wall, through the gate's
  // opening (removed, or lifted), list rebuilds, and an end wall pushed in by the host.
  for (const std::string gate : {"open_mode = \"remove\"\n", "open_mode = \"move\"\nopen_velocity = [0.0, 0.1, 0.0]\n"}) {
    SCOPED_TRACE(gate);
    System culled(gated(gate).scene(), column()), every(gated(gate).scene(), column());
    every.set_strategy(every_wall());
    const int end = static_cast<int>(wall_index(culled, "x_hi"));
    ASSERT_LT(end, static_cast<int>(culled.wall_names().size()));
    double end_at = culled.wall_position(end), end_push = 0;
    while (culled.time() < 0.45) {
      if (culled.time() > 0.3) {  // the end wall closes in on the deposit, then stops
        const double v = end_at > kGate + 6 * kR ? -1.0 : 0.0;
        end_at += v * culled.dt();
        culled.move_wall(end, end_at, v);
        every.move_wall(end, end_at, v);
      }
      culled.step();
      every.step();
      end_push = std::max(end_push, std::fabs(culled.wall_forces()[std::size_t(end)][0]));
    }
    ASSERT_GT(culled.rebuilds(), 0);
    EXPECT_EQ(differing_values(culled, every), 0u);
    EXPECT_GT(end_push, 0.0) << "the moved end wall must have reached grains";
  }
  // Grains at rest, apart, without gravity: no list rebuild until the moving end wall reaches
  // them, so only its "moving" mark makes the culled pass see it coming.
  shoal::test::SceneText t = gated("open_mode = \"remove\"\n");
  t.gravity = "[0.0, 0.0, 0.0]";
  shoal::dem::HostParticles h;
  for (int i = 0; i < 5; ++i) shoal::test::add_grain(h, 0.05 + 3 * kR * i, 0.05, 0.006, kR);
  System culled(t.scene(), h), every(t.scene(), h);
  every.set_strategy(every_wall());
  const int end = static_cast<int>(wall_index(culled, "x_hi"));
  ASSERT_LT(end, static_cast<int>(culled.wall_names().size()));
  double end_at = culled.wall_position(end);
  while (end_at > 0.07) {  // the last grain stood at 0.074 m
    end_at -= culled.dt();  // 1 m/s
    culled.move_wall(end, end_at, -1.0);
    every.move_wall(end, end_at, -1.0);
    culled.step();
    every.step();
  }
  const auto b = every.to_host();
  double x_max = 0;
  for (std::size_t i = 0; i < b.size(); ++i) x_max = std::max(x_max, b.position[3 * i]);
  EXPECT_LT(x_max, end_at) << "the end wall must have pushed the last grain";
  EXPECT_EQ(differing_values(culled, every), 0u);
}

TEST(Integrators, FreeFallMatchesTheDiscreteSolutions) {
  for (const char* integrator : {"velocity_verlet", "euler"}) {
    shoal::test::SceneText t;
    t.gravity = "[0.0, -9.81, 0.0]";
    t.extra_contact = "";
    auto text = t.str();
    text.replace(text.find("[time]\n"), 7, std::string("[time]\nintegrator = \"") + integrator + "\"\n");
    const auto scene = shoal::core::load_scene_text(text, "free-fall.toml");
    shoal::dem::HostParticles h;
    shoal::test::add_grain(h, 0.05, 0.09, 0.05, 0.005);
    System sys(scene, h);
    const int n = 200;
    for (int s = 0; s < n; ++s) sys.step();
    const double dt = scene.time.dt, g = -9.81;
    const auto out = sys.to_host();
    // Velocity Verlet is exact for constant force; symplectic Euler drifts by g dt^2 n / 2.
    const double expected = std::string(integrator) == "euler" ? 0.09 + g * dt * dt * n * (n + 1) / 2.0
                                                               : 0.09 + 0.5 * g * (n * dt) * (n * dt);
    EXPECT_NEAR(out.position[1], expected, 1e-12) << integrator;
    EXPECT_NEAR(out.velocity[1], g * n * dt, 1e-12) << integrator;
  }
}

TEST(Trim, RemovesGrainsAboveAHeightAndKeepsTheSpringsOfTheRest) {
  auto text = gated("");
  text.extra.replace(text.extra.find("open_time = 0.05"), 16, "open_time = 100.0");  // stays closed
  System sys(text.scene(), column());
  while (sys.time() < 0.4) sys.step();
  // At rest: kinetic energy below 1e-4 of the work of lifting the column by one diameter
  // (a stricter bound on the fastest grain would trip on grains that keep rolling).
  auto weight_times_d = [](const shoal::dem::HostParticles& h) {
    double w = 0;
    for (double r : h.radius) w += 2500 * 4.0 / 3.0 * M_PI * r * r * r * 9.81 * 2 * r;
    return w;
  };
  const double at_rest = 1e-4 * weight_times_d(sys.to_host());
  std::printf("[measured] before trim: KE = %.3e J (at-rest bound %.3e J)\n", sys.diagnostics().kinetic(), at_rest);
  ASSERT_LT(sys.diagnostics().kinetic(), at_rest) << "the column must be at rest before the trim";
  const auto before = sys.to_host();
  const double height = 0.02;
  std::size_t expected_kept = 0;
  for (std::size_t i = 0; i < before.size(); ++i) expected_kept += before.position[3 * i + 1] <= height ? 1 : 0;
  ASSERT_GT(expected_kept, 10u);
  ASSERT_LT(expected_kept, before.size());
  // Wall springs by id before the trim.
  auto spring_of = [](System& s) {
    auto h = s.to_host();
    auto hist = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), s.wall_history());
    std::vector<double> by_id(200, 0.0);
    for (std::size_t i = 0; i < h.size(); ++i)
      for (std::size_t w = 0; w < hist.extent(1); ++w) by_id[static_cast<std::size_t>(h.id[i])] += std::fabs(hist(i, w, 0));
    return by_id;
  };
  const auto springs_before = spring_of(sys);
  const std::size_t removed = sys.remove_above(1, height);
  EXPECT_EQ(removed, before.size() - expected_kept);
  EXPECT_EQ(sys.size(), expected_kept);
  const auto after = sys.to_host();
  double loaded = 0;
  const auto springs_after = spring_of(sys);
  for (std::size_t i = 0; i < after.size(); ++i) {
    EXPECT_LE(after.position[3 * i + 1], height);
    const auto id = static_cast<std::size_t>(after.id[i]);
    EXPECT_EQ(springs_after[id], springs_before[id]) << "wall spring of grain " << id << " changed by the trim";
    loaded += springs_after[id];
  }
  EXPECT_GT(loaded, 0.0) << "the kept grains must carry wall springs for this test to mean anything";
  // Unloading releases the elastic energy the removed grains had stored in the
  // contacts below them; the bed must settle again.
  const double t_trim = sys.time();
  while (sys.time() < t_trim + 0.15) sys.step();
  const auto d = sys.diagnostics();
  std::printf("[measured] 0.15 s after trim: KE = %.3e J\n", d.kinetic());
  EXPECT_LT(d.kinetic(), at_rest) << "the trimmed bed must settle again";
  EXPECT_EQ(sys.size(), expected_kept);
}

TEST(Deposit, FrontAndHeightOfABlockIgnoreALoneGrain) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.2, 0.05, 0.02]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  // A block 60 mm long, 3 layers high, 5 grains across (simple cubic, pitch 4 mm) ...
  shoal::dem::HostParticles h;
  for (int i = 0; i < 15; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 5; ++k) shoal::test::add_grain(h, 0.002 + 0.004 * i, 0.002 + 0.004 * j, 0.002 + 0.004 * k, 0.002);
  // ... one grain far downstream, and a pile of grains that rolled against the
  // far wall beyond a gap: neither is the front.
  shoal::test::add_grain(h, 0.15, 0.002, 0.01, 0.002);
  for (int j = 0; j < 3; ++j)
    for (int k = 0; k < 5; ++k) shoal::test::add_grain(h, 0.198, 0.002 + 0.004 * j, 0.002 + 0.004 * k, 0.002);
  System sys(t.scene(), h);
  const double packing = M_PI / 6;  // simple cubic
  const auto d = shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002);
  EXPECT_NEAR(d.front, 0.060, 1e-12);
  EXPECT_NEAR(d.height, 0.012, 1e-12);
  // The same with the scenes' default 5-bin median: the lone grain and the far pile stay out.
  EXPECT_NEAR(shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002, 5).front, 0.060, 1e-12);
  // Bins inside the block: 5 grains across a 20 mm wide domain, 3 high.
  EXPECT_NEAR(d.thickness[3], 3 * 0.004 * 5 * 0.004 / 0.02, 1e-12);
  EXPECT_LT(d.thickness[37], 0.002);  // the lone grain's bin stays thinner than the threshold
  EXPECT_GT(d.thickness[37], 0.0);
  EXPECT_GE(d.thickness[49], 0.002);  // the far pile is thick, but beyond a gap
}

TEST(Deposit, MedianFilterBridgesAOneBinGapAndKeepsASharpEdge) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.2, 0.05, 0.02]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  // The block of the test above (bins 0-14, 3 layers), then a one-layer tail in bins 15 and
  // 17-19: bin 16 is empty, as a thin edge of scattered grains leaves a bin now and then.
  shoal::dem::HostParticles block, tailed;
  for (int i = 0; i < 15; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 5; ++k) shoal::test::add_grain(block, 0.002 + 0.004 * i, 0.002 + 0.004 * j, 0.002 + 0.004 * k, 0.002);
  tailed = block;
  for (int i : {15, 17, 18, 19})
    for (int k = 0; k < 5; ++k) shoal::test::add_grain(tailed, 0.002 + 0.004 * i, 0.002, 0.002 + 0.004 * k, 0.002);
  const double packing = M_PI / 6;
  {
    System sys(t.scene(), block);
    // A sharp edge stays where it is under the median (a 5-bin mean would put it 2 bins out).
    EXPECT_NEAR(shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002, 1).front, 0.060, 1e-12);
    EXPECT_NEAR(shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002, 5).front, 0.060, 1e-12);
  }
  System sys(t.scene(), tailed);
  const auto raw = shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002, 1);
  const auto med = shoal::analysis::deposit_profile(sys, 0, 1, 0.004, packing, 0.002, 5);
  EXPECT_NEAR(raw.thickness[15], 0.004, 1e-12);  // one layer: above the threshold
  EXPECT_EQ(raw.thickness[16], 0.0);
  EXPECT_NEAR(raw.front, 0.064, 1e-12);  // the raw walk stops at the gap
  EXPECT_NEAR(med.front, 0.080, 1e-12);  // the median walks over it to the tail's end
  EXPECT_EQ(med.thickness, raw.thickness);  // the profile itself is not filtered
}

namespace {
/// One grain (R = 2 mm) on a frictional floor (mu = 0.5), rolling resistance mu_r = 0.3 of
/// the given model, under gravity tilted by atan(slope) (x periodic: an endless incline).
/// Returns the grain's x velocity at t1 and t2 and its x displacement between them.
struct InclineRun {
  double v1 = 0, v2 = 0, dx = 0, t1 = 0, t2 = 0;
};
InclineRun incline(double slope, const std::string& model) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.02, 0.02, 0.01]";
  t.periodic = "[true, false, false]";
  const double c = 1 / std::sqrt(1 + slope * slope), s = slope * c;
  t.gravity = "[" + std::to_string(9.81 * s) + ", " + std::to_string(-9.81 * c) + ", 0.0]";
  t.diameter = 2 * kR;
  t.youngs_modulus = 1e7;
  t.restitution = 0.3;
  t.friction = 0.5;
  t.extra_contact = "rolling_friction = 0.3\nrolling_model = \"" + model + "\"\n";
  t.extra = "[walls]\nfriction = 0.5\n";
  shoal::dem::HostParticles h;
  shoal::test::add_grain(h, 0.01, kR, 0.005, kR);
  System sys(t.scene(), h);
  InclineRun r;
  auto run_to = [&](double time, double& v, double& x) {
    while (sys.time() < time) sys.step();
    const auto g = sys.to_host();
    v = g.velocity[0];
    x = g.position[0];
    return sys.time();
  };
  double x1 = 0, x2 = 0;
  r.t1 = run_to(0.05, r.v1, x1);
  r.t2 = run_to(0.2, r.v2, x2);
  r.dx = x2 - x1;  // no wrap: the grain moves less than the period either way
  return r;
}
}  // namespace

TEST(RollingResistance, SpringHoldsAGrainOnAnInclineBelowMuRAndBothModelsRollAbove) {
  // Rolling without slip against a resisting torque mu_r R F_n: a = g (sin - mu_r cos) / 1.4
  // (I = 0.4 m R^2) when tan > mu_r; below, the elastic-plastic spring holds the grain still
  // (the constant torque only on average, chattering).
  const InclineRun held = incline(0.2, "spring");
  std::printf("  slope 0.2, spring: v = %.3e m/s, drift %.3e m over %.2f s\n", held.v2, held.dx, held.t2 - held.t1);
  EXPECT_LT(std::fabs(held.v2), 1e-5);
  EXPECT_LT(std::fabs(held.dx), 1e-3 * kR);
  const double slope = 0.4, c = 1 / std::sqrt(1 + slope * slope), s = slope * c;
  const double a_exact = 9.81 * (s - 0.3 * c) / 1.4;
  for (const char* model : {"spring", "constant"}) {
    const InclineRun r = incline(slope, model);
    const double a = (r.v2 - r.v1) / (r.t2 - r.t1);
    std::printf("  slope 0.4, %s: a = %.4f m/s^2 (exact %.4f)\n", model, a, a_exact);
    EXPECT_NEAR(a, a_exact, 0.02 * a_exact) << model;
  }
}
