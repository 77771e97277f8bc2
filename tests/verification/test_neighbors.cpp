// Neighbour list against a brute-force search, histories across rebuilds and
// reorders, and half-list/full-list force agreement.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <map>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <string>
#include <utility>

#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"
#include "harness/exec_space.hpp"
#include "harness/scenes.hpp"

namespace {

using shoal::test::ExecSpace;
using System = shoal::dem::DemSystem<ExecSpace>;
using PairSet = std::set<std::pair<std::int64_t, std::int64_t>>;

shoal::dem::HostParticles random_grains(std::size_t n, double box, double r_mean, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  shoal::dem::HostParticles h;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = r_mean * (0.8 + 0.4 * u(rng));
    shoal::test::add_grain(h, r + (box - 2 * r) * u(rng), r + (box - 2 * r) * u(rng),
                           r + (box - 2 * r) * u(rng), r);
  }
  return h;
}

/// Pairs within r_i + r_j + skin, by ids, from the engine's list.
PairSet listed_pairs(System& sys) {
  auto& list = sys.neighbor_list();
  auto offsets = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.offsets);
  auto nbr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list.neighbors);
  const auto h = sys.to_host();
  PairSet out;
  for (std::size_t i = 0; i < h.size(); ++i)
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      const auto a = h.id[i], b = h.id[static_cast<std::size_t>(shoal::dem::neighbor_index(nbr(k)))];
      const bool inserted = out.insert({std::min(a, b), std::max(a, b)}).second;
      // A half list holds each pair once; a full list twice (once per row).
      if (list.half) {
        EXPECT_TRUE(inserted) << "pair listed twice: " << a << ", " << b;
      }
    }
  return out;
}

PairSet brute_force_pairs(const shoal::dem::HostParticles& h, double skin, const double box[3],
                          const bool periodic[3]) {
  PairSet out;
  for (std::size_t i = 0; i < h.size(); ++i)
    for (std::size_t j = i + 1; j < h.size(); ++j) {
      double d2 = 0;
      for (int a = 0; a < 3; ++a) {
        double d = h.position[3 * j + static_cast<std::size_t>(a)] - h.position[3 * i + static_cast<std::size_t>(a)];
        if (periodic[a]) d -= box[a] * std::floor(d / box[a] + 0.5);
        d2 += d * d;
      }
      const double reach = h.radius[i] + h.radius[j] + skin;
      if (d2 < reach * reach) out.insert({std::min(h.id[i], h.id[j]), std::max(h.id[i], h.id[j])});
    }
  return out;
}

void check_against_brute_force(std::size_t n, bool periodic_axes, const std::string& list_kind) {
  shoal::test::SceneText t;
  t.domain_hi = "[0.1, 0.1, 0.1]";
  if (periodic_axes) t.periodic = "[true, false, true]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  t.force_list = list_kind;
  const auto scene = t.scene();
  // Small sets are packed into a corner so that they have pairs at all.
  const double extent = std::max(0.012, 0.1 * std::cbrt(static_cast<double>(n) / 1e4));
  System sys(scene, random_grains(n, extent, 0.002, 17 + static_cast<unsigned>(n)));
  const double box[3] = {0.1, 0.1, 0.1};
  const bool periodic[3] = {periodic_axes, false, periodic_axes};
  const double skin = scene.neighbors.skin;
  const PairSet expected = brute_force_pairs(sys.to_host(), skin, box, periodic);
  EXPECT_EQ(listed_pairs(sys), expected) << "n = " << n;
  // After an explicit reorder the same pairs are found.
  sys.rebuild(true);
  EXPECT_EQ(listed_pairs(sys), brute_force_pairs(sys.to_host(), skin, box, periodic)) << "n = " << n;
  if (n >= 17) {
    EXPECT_GT(expected.size(), n / 4) << "too few pairs for a meaningful comparison";
  }
  if (periodic_axes && n >= 10000) {
    // Some pairs must be images across the periodic faces.
    const auto h = sys.to_host();
    std::size_t across = 0;
    std::vector<std::size_t> row(h.size());
    for (std::size_t i = 0; i < h.size(); ++i) row[static_cast<std::size_t>(h.id[i])] = i;
    for (const auto& [a, b] : expected) {
      const double dx = h.position[3 * row[static_cast<std::size_t>(a)]] - h.position[3 * row[static_cast<std::size_t>(b)]];
      if (std::fabs(dx) > 0.05) ++across;
    }
    EXPECT_GT(across, 0u);
  }
}

}  // namespace

TEST(NeighborList, MatchesBruteForce) {
  for (std::size_t n : {0, 1, 17, 10000}) check_against_brute_force(n, false, "half");
}

TEST(NeighborList, MatchesBruteForceAcrossPeriodicBoundaries) {
  for (std::size_t n : {0, 1, 17, 10000}) check_against_brute_force(n, true, "half");
  check_against_brute_force(2000, true, "full");
}

namespace {
/// A cube of side `side` [m], periodic in x, walls elsewhere, gravity, soft frictional grains.
shoal::test::SceneText dense_cloud_scene(double side) {
  shoal::test::SceneText t;
  t.domain_hi = "[" + std::to_string(side) + ", " + std::to_string(side) + ", " + std::to_string(side) + "]";
  t.periodic = "[true, false, false]";
  t.gravity = "[0.0, -9.81, 0.0]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  t.restitution = 0.3;
  t.friction = 0.5;
  return t;
}

/// Steps a dense random cloud (overlaps, gravity, friction, walls) with a full list and
/// with a half list in slab phases and through a ScatterView; all three forces agree.
void check_half_and_full_forces(std::size_t n, double side, const std::string& extra_contact = "") {
  shoal::test::SceneText t = dense_cloud_scene(side);
  t.extra_contact = extra_contact;
  const auto h = random_grains(n, side, 0.002, 3);
  t.force_list = "half";
  System phased(t.scene(), h);
  System scatter(t.scene(), h);
  System::PassStrategy scatter_only;
  scatter_only.slab_phases = false;
  scatter.set_strategy(scatter_only);
  t.force_list = "full";
  System full(t.scene(), h);
  ASSERT_TRUE(phased.half_list());
  ASSERT_FALSE(full.half_list());
  for (int s = 0; s < 20; ++s) {
    phased.step();
    scatter.step();
    full.step();
  }
  EXPECT_FALSE(scatter.phased_contacts());
  const bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, System::memory_space>::accessible;
  std::printf("  %zu grains: half list %s\n", n, phased.phased_contacts() ? "in slab phases" : "through a ScatterView");
  // One thread always runs in phases; at 2e4 grains there are slabs enough for the threads.
  if (host && (n >= 20000 || ExecSpace().concurrency() == 1)) EXPECT_TRUE(phased.phased_contacts());
  auto ff = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), full.particles().f);
  auto tf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), full.particles().t);
  auto idf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), full.particles().id);
  std::vector<std::size_t> row_of_id(h.size());
  for (std::size_t i = 0; i < h.size(); ++i) row_of_id[static_cast<std::size_t>(idf(i))] = i;
  for (System* half : {&phased, &scatter}) {
    auto fh = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), half->particles().f);
    auto th = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), half->particles().t);
    auto idh = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), half->particles().id);
    double fmax = 0, fdiff = 0, tmax = 0, tdiff = 0;
    for (std::size_t i = 0; i < h.size(); ++i) {
      const std::size_t j = row_of_id[static_cast<std::size_t>(idh(i))];
      for (int c = 0; c < 3; ++c) {
        fmax = std::max(fmax, std::fabs(fh(i, c)));
        fdiff = std::max(fdiff, std::fabs(fh(i, c) - ff(j, c)));
        tmax = std::max(tmax, std::fabs(th(i, c)));
        tdiff = std::max(tdiff, std::fabs(th(i, c) - tf(j, c)));
      }
    }
    ASSERT_GT(fmax, 0.0);
    // 20 steps of a chaotic system amplify summation-order round-off a little.
    EXPECT_LT(fdiff / fmax, 1e-9);
    EXPECT_LT(tdiff / tmax, 1e-9);
  }
}
}  // namespace

TEST(NeighborList, HalfAndFullListsGiveTheSameForces) {
  check_half_and_full_forces(1500, 0.05);
  check_half_and_full_forces(20000, 0.12);
  // Rolling springs: a second history per listed pair, in both layouts.
  check_half_and_full_forces(1500, 0.05, "rolling_friction = 0.3\nrolling_model = \"spring\"\n");
}

TEST(ContactHistory, RollingSpringsSurviveRebuildsReordersAndRestarts) {
  // A dense cloud settling under gravity with rolling springs (grain-grain and grain-wall):
  // 600 steps straight against 300, a checkpoint, a new system restored from it and 300
  // more. The states agree to round-off; restoring without the rolling springs does not
  // (so the springs carry the state the test checks).
  shoal::test::SceneText t = dense_cloud_scene(0.05);
  t.extra_contact = "rolling_friction = 0.3\nrolling_model = \"spring\"\n";
  const auto h = random_grains(1500, 0.05, 0.002, 7);
  const auto scene = t.scene();
  System straight(scene, h), first(scene, h);
  for (int s = 0; s < 300; ++s) {
    straight.step();
    first.step();
  }
  shoal::io::Checkpoint saved;
  first.save_state(saved);
  ASSERT_TRUE(saved.has("dem.list.rolling_history"));
  ASSERT_TRUE(saved.has("dem.wall_rolling_history"));
  shoal::io::Checkpoint without = saved;
  without.reals.erase("dem.list.rolling_history");
  without.reals.erase("dem.wall_rolling_history");
  System second(scene, System::checkpoint_particles(saved)), unloaded(scene, System::checkpoint_particles(without));
  second.restore_state(saved);
  unloaded.restore_state(without);
  for (int s = 0; s < 300; ++s) {
    straight.step();
    second.step();
    unloaded.step();
  }
  ASSERT_GT(straight.rebuilds(), 0);
  auto spin_difference = [&](System& other, double& dx) {
    const auto a = straight.to_host(), b = other.to_host();
    std::vector<std::size_t> row_of(a.size());
    for (std::size_t i = 0; i < b.size(); ++i) row_of[static_cast<std::size_t>(b.id[i])] = i;
    double dw = 0, wmax = 0;
    dx = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::size_t j = row_of[static_cast<std::size_t>(a.id[i])];
      for (std::size_t c = 0; c < 3; ++c) {
        dx = std::max(dx, std::fabs(a.position[3 * i + c] - b.position[3 * j + c]));
        dw = std::max(dw, std::fabs(a.angular_velocity[3 * i + c] - b.angular_velocity[3 * j + c]));
        wmax = std::max(wmax, std::fabs(a.angular_velocity[3 * i + c]));
      }
    }
    return dw / wmax;
  };
  double dx = 0, dx_unloaded = 0;
  const double restored = spin_difference(second, dx);
  const double dropped = spin_difference(unloaded, dx_unloaded);
  std::printf("  max spin difference / max spin: restored %.3e, without rolling springs %.3e\n", restored, dropped);
  EXPECT_LT(dx, 1e-9 * 0.004);
  EXPECT_LT(restored, 1e-6);
  EXPECT_GT(dropped, 1e3 * std::max(restored, 1e-12));
}

TEST(DemSystem, WallCullingAcrossAPeriodicAxisChangesNothing) {
  // A dense random cloud falling onto the floor between walls (periodic in x), with friction:
  // the wall pass over the walls near each grain (the default) against every grain testing
  // every wall (see Gate.WallCullingChangesNothing): the same state to the last bit through
  // rebuilds and reorders, grains wrapping across the periodic axis included, and the same
  // wall forces (a reduction in a fixed order, so exactly equal).
  const shoal::test::SceneText t = dense_cloud_scene(0.05);
  const auto h = random_grains(1500, 0.05, 0.002, 5);
  System culled(t.scene(), h), every(t.scene(), h);
  System::PassStrategy all_walls;
  all_walls.cull_walls = false;
  every.set_strategy(all_walls);
  for (int s = 0; s < 400; ++s) {
    culled.step();
    every.step();
  }
  ASSERT_GT(culled.rebuilds(), 0);
  const auto a = culled.to_host(), e = every.to_host();
  ASSERT_EQ(a.size(), e.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c)
      if (e.position[3 * i + c] != a.position[3 * i + c] || e.velocity[3 * i + c] != a.velocity[3 * i + c]) ++differ;
  EXPECT_EQ(differ, 0u);
  const auto fa = culled.wall_forces(), fe = every.wall_forces();
  double floor_force = 0;
  for (std::size_t k = 0; k < fa.size(); ++k)
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_EQ(fa[k][c], fe[k][c]) << "wall " << k;
      floor_force = std::max(floor_force, std::fabs(fa[k][c]));
    }
  EXPECT_GT(floor_force, 0.0);  // the walls were touched
}

TEST(DemSystem, ContactLanesChangeNothing) {
  // The host contact rows' evaluation in lanes (contact::ContactLanes, host_lanes pairs at a
  // time across rows, the default for Hertz-Mindlin without rolling resistance) against the
  // scalar row: a dense frictional cloud falling onto the floor through rebuilds and reorders.
  // The same law and order of sums; the two forms may contract into FMAs differently, so
  // round-off is allowed, grown by 400 steps of a chaotic packing, and nothing more (measured
  // with g++ 12, lanes of four and of eight alike: half the values differ in their last bits,
  // max |dx| 5e-15 m, max |dv| 2e-12 m/s).
  const shoal::test::SceneText t = dense_cloud_scene(0.05);
  const auto h = random_grains(1500, 0.05, 0.002, 5);
  System lanes(t.scene(), h), scalar(t.scene(), h);
  System::PassStrategy one_at_a_time;
  one_at_a_time.lanes = false;
  scalar.set_strategy(one_at_a_time);
  for (int s = 0; s < 400; ++s) {
    lanes.step();
    scalar.step();
  }
  ASSERT_GT(lanes.rebuilds(), 0);
  const auto a = lanes.to_host(), b = scalar.to_host();
  ASSERT_EQ(a.size(), b.size());
  double dx = 0, dv = 0, vmax = 0;
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      dx = std::max(dx, std::fabs(a.position[3 * i + c] - b.position[3 * i + c]));
      dv = std::max(dv, std::fabs(a.velocity[3 * i + c] - b.velocity[3 * i + c]));
      vmax = std::max(vmax, std::fabs(b.velocity[3 * i + c]));
      if (a.position[3 * i + c] != b.position[3 * i + c] || a.velocity[3 * i + c] != b.velocity[3 * i + c]) ++differ;
    }
  std::printf("[measured] lanes vs scalar row after 400 steps: %zu of %zu values differ; max |dx| %.3g m, max |dv| %.3g m/s\n",
              differ, 6 * a.size(), dx, dv);
  EXPECT_GT(vmax, 0.01);  // the cloud moved
  EXPECT_LT(dx, 1e-12);   // the box is 0.05 m
  EXPECT_LT(dv, 1e-9 * vmax);
}

TEST(DemSystem, ContactLanesTakeOverWhenRollingAidsComeOff) {
  // The rolling spring model with preparation aids (mu_r = 0.5 until t = 100 dt, then the
  // scene's mu_r = 0, as wet_loose.toml): while the aids hold, the scalar row with rolling
  // springs; after them the spring carries no torque and the lanes apply. Against
  // the scalar row throughout: identical while the aids hold, round-off after (as
  // ContactLanesChangeNothing).
  shoal::test::SceneText t = dense_cloud_scene(0.05);
  const double dt = System(t.scene(), random_grains(10, 0.05, 0.002, 5)).dt();
  t.extra_contact = "rolling_model = \"spring\"\naids_until = " + std::to_string(100.5 * dt) +
                    "\naid_rolling_friction = 0.5\n";
  const auto h = random_grains(1500, 0.05, 0.002, 5);
  System lanes(t.scene(), h), scalar(t.scene(), h);
  System::PassStrategy one_at_a_time;
  one_at_a_time.lanes = false;
  scalar.set_strategy(one_at_a_time);
  const bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, System::memory_space>::accessible;
  for (int s = 0; s < 400; ++s) {
    lanes.step();
    scalar.step();
    if (s == 50) {
      EXPECT_FALSE(lanes.contact_lanes_used()) << "mu_r = 0.5: the rolling row";
      const auto a = lanes.to_host(), b = scalar.to_host();
      EXPECT_EQ(a.position, b.position);
      EXPECT_EQ(a.velocity, b.velocity);
    }
  }
  EXPECT_EQ(lanes.contact_lanes_used(), host) << "mu_r = 0 after the aids: the lanes (host)";
  EXPECT_FALSE(scalar.contact_lanes_used());
  const auto a = lanes.to_host(), b = scalar.to_host();
  double dx = 0, dv = 0, vmax = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      dx = std::max(dx, std::fabs(a.position[3 * i + c] - b.position[3 * i + c]));
      dv = std::max(dv, std::fabs(a.velocity[3 * i + c] - b.velocity[3 * i + c]));
      vmax = std::max(vmax, std::fabs(b.velocity[3 * i + c]));
    }
  std::printf("[measured] lanes after the rolling aids vs the rolling row: max |dx| %.3g m, max |dv| %.3g m/s\n", dx, dv);
  EXPECT_GT(vmax, 0.01);
  EXPECT_LT(dx, 1e-12);
  EXPECT_LT(dv, 1e-9 * vmax);
}

TEST(ContactHistory, PackingSpringsLoadIntoANewSystem) {
  // What a preparation writes into its packing file (every grain-grain spring by id) loads into
  // a system built afresh from the same grains: the same springs on the same pairs (to the
  // bit: both are the list's single-precision values). Wall springs are not carried.
  const shoal::test::SceneText t = dense_cloud_scene(0.05);
  const auto h = random_grains(1500, 0.05, 0.002, 5);
  System a(t.scene(), h);
  for (int s = 0; s < 300; ++s) a.step();
  const shoal::io::ContactTable table = a.contact_springs();
  ASSERT_GT(table.size(), 500u);
  double loaded_norm = 0;
  for (double x : table.spring) loaded_norm = std::max(loaded_norm, std::fabs(x));
  EXPECT_GT(loaded_norm, 0.0);  // the springs are loaded
  System b(t.scene(), a.to_host());
  EXPECT_EQ(b.seed_contact_springs(table), table.size());
  const shoal::io::ContactTable again = b.contact_springs();
  ASSERT_EQ(again.size(), table.size());
  std::map<std::pair<std::int64_t, std::int64_t>, std::array<double, 3>> by_pair;
  for (std::size_t c = 0; c < table.size(); ++c)
    by_pair[{table.ids[2 * c], table.ids[2 * c + 1]}] = {table.spring[3 * c], table.spring[3 * c + 1], table.spring[3 * c + 2]};
  for (std::size_t c = 0; c < again.size(); ++c) {
    const auto it = by_pair.find({again.ids[2 * c], again.ids[2 * c + 1]});
    ASSERT_NE(it, by_pair.end());
    for (int k = 0; k < 3; ++k) EXPECT_EQ(again.spring[3 * c + k], it->second[k]);
  }
}

TEST(ContactHistory, SurvivesForcedRebuildsAndReorders) {
  // Grains resting on a frictional floor and on each other after being pushed
  // sideways: springs are loaded. A forced rebuild with reorder must not change
  // what happens next.
  shoal::test::SceneText t;
  t.domain_hi = "[0.05, 0.05, 0.02]";
  t.gravity = "[0.0, -9.81, 0.0]";
  t.diameter = 0.004;
  t.youngs_modulus = 1e6;
  t.restitution = 0.3;
  t.friction = 0.5;
  t.sort_interval = 0;  // no automatic reorders: only the forced one differs
  shoal::dem::HostParticles h;
  for (int i = 0; i < 8; ++i) shoal::test::add_grain(h, 0.004 + 0.0041 * i, 0.002, 0.01, 0.002, 0.02);
  for (int i = 0; i < 7; ++i) shoal::test::add_grain(h, 0.00605 + 0.0041 * i, 0.0056, 0.01, 0.002, 0.02);
  System a(t.scene(), h), b(t.scene(), h);
  for (int s = 0; s < 3000; ++s) {
    a.step();
    b.step();
  }
  // The springs are loaded (the grains were sliding and are now held by friction).
  auto hist = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), b.wall_history());
  double spring = 0;
  for (std::size_t i = 0; i < hist.extent(0); ++i)
    for (std::size_t w = 0; w < hist.extent(1); ++w) spring = std::max(spring, static_cast<double>(std::fabs(hist(i, w, 0))));
  ASSERT_GT(spring, 0.0);
  b.rebuild(true);
  b.rebuild(false);
  b.rebuild(true);
  ASSERT_GT(b.reorders(), a.reorders());
  for (int s = 0; s < 500; ++s) {
    a.step();
    b.step();
  }
  const auto ha = a.to_host(), hb = b.to_host();
  std::vector<std::size_t> row_of_id(ha.size());
  for (std::size_t i = 0; i < hb.size(); ++i) row_of_id[static_cast<std::size_t>(hb.id[i])] = i;
  double diff = 0, scale = 0;
  for (std::size_t i = 0; i < ha.size(); ++i) {
    const std::size_t j = row_of_id[static_cast<std::size_t>(ha.id[i])];
    for (std::size_t c = 0; c < 3; ++c) {
      diff = std::max(diff, std::fabs(ha.velocity[3 * i + c] - hb.velocity[3 * j + c]));
      scale = std::max(scale, std::fabs(ha.velocity[3 * i + c]));
    }
  }
  EXPECT_LT(diff, 1e-12 + 1e-9 * scale) << "velocities diverged after a forced rebuild/reorder";
}

TEST(DemSystem, HandlesZeroAndOneGrain) {
  shoal::test::SceneText t;
  t.gravity = "[0.0, -9.81, 0.0]";
  System empty(t.scene(), shoal::dem::HostParticles{});
  for (int s = 0; s < 10; ++s) empty.step();
  EXPECT_EQ(empty.diagnostics().contacts, 0);
  shoal::dem::HostParticles one;
  shoal::test::add_grain(one, 0.05, 0.05, 0.05, 0.01);
  System single(t.scene(), one);
  for (int s = 0; s < 100; ++s) single.step();
  // Free fall: v = g t exactly for the symplectic integrator's velocity.
  EXPECT_NEAR(single.to_host().velocity[1], -9.81 * single.time(), 1e-9);
}
