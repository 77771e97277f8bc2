// The DEM over MPI processes (run under mpiexec -n 1..4 by CTest) against the same system on
// one process, built first on every process with the serial communicator: the same grains
// (count and ids), and after hundreds of steps with list builds, migrations across the cut
// planes and across the periodic wrap, every grain's position, velocity, force and torque to
// round-off; total momentum conserved in a periodic box; the settled study-size column's forces
// after one step. Each test runs with the pairs across a process boundary evaluated on both
// processes and once (with the reverse communication of the reactions).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <map>
#include <memory>
#include <vector>

#include "core/scene.hpp"
#include "dem/dem_system.hpp"
#include "dem/packing.hpp"
#include "harness/mpi.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {
namespace {

using Space = Kokkos::DefaultExecutionSpace;

// Grains falling onto the frictional floor (the domain's y faces are walls), periodic along x
// and z (the split axis x wraps).
const char* kBed = R"(
[scene]
name = "mpi_bed"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["24 d", "16 d", "6 d"]
periodic = [true, false, true]
gravity = [0.0, -9.81, 0.0]
[particles]
count = 1000
diameter = "1 d"
diameter_std = 0.1
region_lo = [0.0, 0.0, 0.0]
region_hi = ["24 d", "14 d", "6 d"]
spacing_factor = 1.0
velocity_noise = 0.3
seed = 5
[particles.material]
youngs_modulus = 1.0e7
[contact]
restitution = 0.3
friction = 0.5
[time]
t_end = 1.0
impact_velocity = 0.5
)";

// No walls, no gravity: every axis periodic, grains in random motion.
const char* kGas = R"(
[scene]
name = "mpi_periodic"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["24 d", "8 d", "8 d"]
periodic = [true, true, true]
gravity = [0.0, 0.0, 0.0]
[particles]
count = 700
diameter = "1 d"
diameter_std = 0.1
region_lo = [0.0, 0.0, 0.0]
region_hi = ["24 d", "8 d", "8 d"]
spacing_factor = 1.0
velocity_noise = 1.0
seed = 9
[particles.material]
youngs_modulus = 1.0e7
[contact]
restitution = 0.5
friction = 0.4
[time]
t_end = 1.0
impact_velocity = 1.0
)";

// One layer of grains dropped onto the frictional floor while moving at 0.3 m/s along x
// (gravity 100 m/s^2: they land within 1.5 ms), periodic along x: grains cross the cut planes
// and the wrap while sliding; the floor's tangential springs travel with them.
const char* kSlide = R"(
[scene]
name = "mpi_slide"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["24 d", "4 d", "4 d"]
periodic = [true, false, true]
gravity = [0.0, -100.0, 0.0]
[particles]
count = 40
diameter = "1 d"
diameter_std = 0.1
region_lo = [0.0, 0.0, 0.0]
region_hi = ["24 d", "1.2 d", "4 d"]
spacing_factor = 1.0
velocity = [0.3, 0.0, 0.0]
seed = 2
[particles.material]
youngs_modulus = 1.0e7
[contact]
restitution = 0.3
friction = 0.5
[time]
t_end = 1.0
impact_velocity = 0.3
)";

/// Per grain (by id): x, v, f, t, radius (13 values); gathered on the first process.
std::map<std::int64_t, std::array<double, 13>> state(DemSystem<Space>& dem) {
  auto& p = dem.particles();
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.x);
  auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.v);
  auto f = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.f);
  auto t = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.t);
  auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.id);
  auto r = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.radius);
  std::vector<double> values;
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < p.n; ++i) {
    ids.push_back(id(i));
    for (int c = 0; c < 3; ++c) values.push_back(x(i, c));
    for (int c = 0; c < 3; ++c) values.push_back(v(i, c));
    for (int c = 0; c < 3; ++c) values.push_back(f(i, c));
    for (int c = 0; c < 3; ++c) values.push_back(t(i, c));
    values.push_back(r(i));
  }
  return test::gather_by_id<13>(ids, values);
}

struct Outcome {
  std::map<std::int64_t, std::array<double, 13>> grains;
  int rebuilds = 0;
  std::size_t count = 0;
  std::int64_t migrated = 0;  // grains that changed process at list builds (all processes)
};

/// `steps` steps of the scene on the installed communicator.
Outcome run(const core::Scene& scene, int steps) {
  DemSystem<Space> dem(scene, make_initial_particles(scene));
  for (int s = 0; s < steps; ++s) dem.step();
  Outcome r;
  r.count = dem.global_size();
  r.rebuilds = dem.rebuilds();
  r.migrated = dem.migrated();
  EXPECT_EQ(dem.distributed(), parallel::world().size() > 1);
  EXPECT_EQ(dem.boundary_pairs_once(), dem.distributed() && dem.half_list() && scene.parallel.boundary_pairs == "once");
  r.grains = state(dem);
  return r;
}

/// The serial reference: built with the serial communicator on every process.
Outcome serial_run(const core::Scene& scene, int steps) {
  return test::on_one_process([&] { return run(scene, steps); });
}

/// Largest difference of position (over d), velocity and force/torque (over their largest
/// magnitude) between two runs, by id, on the first process.
void expect_same(const Outcome& a, const Outcome& b, double d, double tol) {
  if (!parallel::world().root()) return;
  ASSERT_EQ(a.grains.size(), b.grains.size());
  double fmax = 0, tmax = 0, vmax = 0;
  for (const auto& [id, g] : a.grains)
    for (int c = 0; c < 3; ++c) {
      vmax = std::max(vmax, std::fabs(g[std::size_t(3 + c)]));
      fmax = std::max(fmax, std::fabs(g[std::size_t(6 + c)]));
      tmax = std::max(tmax, std::fabs(g[std::size_t(9 + c)]));
    }
  double dx = 0, dv = 0, df = 0, dt = 0;
  for (const auto& [id, g] : a.grains) {
    const auto it = b.grains.find(id);
    ASSERT_NE(it, b.grains.end()) << "grain " << id << " lost";
    const auto& h = it->second;
    for (int c = 0; c < 3; ++c) {
      dx = std::max(dx, std::fabs(g[std::size_t(c)] - h[std::size_t(c)]));
      dv = std::max(dv, std::fabs(g[std::size_t(3 + c)] - h[std::size_t(3 + c)]));
      df = std::max(df, std::fabs(g[std::size_t(6 + c)] - h[std::size_t(6 + c)]));
      dt = std::max(dt, std::fabs(g[std::size_t(9 + c)] - h[std::size_t(9 + c)]));
    }
  }
  EXPECT_LT(dx / d, tol) << "positions";
  EXPECT_LT(dv / vmax, tol) << "velocities";
  EXPECT_LT(df / fmax, tol) << "forces";
  EXPECT_LT(dt / tmax, tol) << "torques";
  std::printf("[ compare  ] max |dx|/d %.2e, |dv|/vmax %.2e, |df|/fmax %.2e, |dt|/tmax %.2e\n", dx / d, dv / vmax,
              df / fmax, dt / tmax);
}

/// Both ways of evaluating the pairs across a process boundary (parallel.boundary_pairs).
class MpiDemPairs : public ::testing::TestWithParam<const char*> {
 protected:
  std::vector<std::string> pairs() const { return {std::string("parallel.boundary_pairs=\"") + GetParam() + "\""}; }
};

TEST_P(MpiDemPairs, BedMatchesOneProcessThroughBuildsAndMigrations) {
  const core::Scene scene = core::load_scene_text(kBed, "mpi_bed.toml", pairs());
  // 600 steps (0.6 contact times each): grains fall, collide, touch the floor; lists rebuilt.
  const Outcome one = serial_run(scene, 600);
  const Outcome many = run(scene, 600);
  EXPECT_EQ(many.count, one.count);
  EXPECT_GE(one.rebuilds, 3);
  EXPECT_EQ(many.rebuilds, one.rebuilds);  // the trigger is a global decision
  if (parallel::world().size() > 1) EXPECT_GT(many.migrated, 0);
  // Round-off: sums over contacts run in another order on several processes (their ghosts).
  expect_same(one, many, 1e-3, 1e-9);
}

TEST_P(MpiDemPairs, PeriodicBoxConservesMomentumAndMatchesOneProcess) {
  const core::Scene scene = core::load_scene_text(kGas, "mpi_periodic.toml", pairs());
  const Outcome start = run(scene, 0);
  const Outcome one = serial_run(scene, 1000);
  const Outcome many = run(scene, 1000);
  EXPECT_EQ(many.count, one.count);
  EXPECT_GE(one.rebuilds, 5);
  if (parallel::world().size() > 1) EXPECT_GT(many.migrated, 0);
  if (parallel::world().root()) {
    // Total momentum, sum of r^3 v (one density): contact forces come in equal and opposite
    // pairs, evaluated from the same operands on both processes of a pair split by a cut.
    double p0[3] = {0, 0, 0}, p1[3] = {0, 0, 0}, scale = 0;
    for (const auto& [id, g] : start.grains)
      for (int c = 0; c < 3; ++c) {
        const double m = g[12] * g[12] * g[12];
        p0[c] += m * g[std::size_t(3 + c)];
        scale += m * std::fabs(g[std::size_t(3 + c)]);
      }
    for (const auto& [id, g] : many.grains)
      for (int c = 0; c < 3; ++c) p1[c] += g[12] * g[12] * g[12] * g[std::size_t(3 + c)];
    for (int c = 0; c < 3; ++c) EXPECT_LT(std::fabs(p1[c] - p0[c]) / scale, 1e-12) << "momentum component " << c;
  }
  expect_same(one, many, 1e-3, 1e-9);
}

TEST_P(MpiDemPairs, SettledStudyColumnMatchesOneProcessAfterOneStep) {
  // The study-size dense column (cases/column_collapse/packings/dense.h5: 84 517 grains settled
  // behind the gate, with their contact springs) in its collapse scene: after one step every
  // grain's force and torque is one process's to round-off, the grain count the same.
  const char* source = std::getenv("SHOAL_SOURCE_DIR");
  if (source == nullptr) GTEST_SKIP() << "SHOAL_SOURCE_DIR not set (CTest sets it)";
  const core::Scene scene = core::load_scene(std::string(source) + "/cases/column_collapse/dry_dense.toml",
                                             {"particles.from=\"packings/dense.h5\"", pairs()[0]});
  const Outcome one = serial_run(scene, 1);
  const Outcome many = run(scene, 1);
  EXPECT_EQ(many.count, one.count);
  EXPECT_EQ(one.count, 84517u);
  expect_same(one, many, 1e-3, 1e-9);
}

TEST_P(MpiDemPairs, GrainsSlidingThroughTheCutsKeepTheirSprings) {
  const core::Scene scene = core::load_scene_text(kSlide, "mpi_slide.toml", pairs());
  // 4000 steps: 0.3 m/s over about 5 d of travel per 0.016 s... every grain slides across at
  // least one cut plane; friction decelerates them through the floor's tangential springs.
  const Outcome one = serial_run(scene, 4000);
  const Outcome many = run(scene, 4000);
  EXPECT_EQ(many.count, one.count);
  if (parallel::world().size() > 1) EXPECT_GT(many.migrated, 0);
  expect_same(one, many, 1e-3, 1e-9);
  if (parallel::world().root()) {
    // The layer slid and slowed: the springs did their work (a lost spring restarts at zero
    // and gives another trajectory, far outside round-off).
    double vx = 0;
    for (const auto& [id, g] : one.grains) vx += g[3] / double(one.grains.size());
    EXPECT_GT(vx, 0.0);
    EXPECT_LT(vx, 0.3);
    std::printf("[ slide    ] mean vx %.4f m/s after 4000 steps, %lld grains changed process\n", vx,
                static_cast<long long>(many.migrated));
  }
}

INSTANTIATE_TEST_SUITE_P(BoundaryPairs, MpiDemPairs, ::testing::Values("both", "once"));

}  // namespace
}  // namespace shoal::dem

int main(int argc, char** argv) { return shoal::test::mpi_test_main(argc, argv); }
