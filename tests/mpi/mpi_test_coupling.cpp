// CFD-DEM over MPI processes (run under mpiexec -n 1..4 by CTest). Every process holds the
// whole fluid grid and deposits its own grains into it; the cells are summed over processes,
// so every process steps the same fluid. Against the same system on one process (built with
// the serial communicator on every process): the deposited volume is the grains' to
// round-off; a settling suspension split across processes gives every grain's position,
// velocity and force and the fluid's velocity and pressure to round-off; grain + fluid
// momentum is conserved in a periodic box; a coupled checkpoint written on this process
// count restarts on one process and goes on as the run that never stopped, to round-off; the
// coarse-grained fields (stress from the contact moments, strain rate, phi, pore pressure) are
// one process's, with the boundary pairs evaluated on both processes or once.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "core/scene.hpp"
#include "coupling/coupled_system.hpp"
#include "dem/dem_system.hpp"
#include "dem/packing.hpp"
#include "harness/mpi.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5_io.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "sim/cg_output.hpp"

namespace shoal::coupling {
namespace {

using Space = Kokkos::DefaultExecutionSpace;
using Dem = dem::DemSystem<Space>;
using Coupled = CoupledSystem<Space>;
constexpr int G = cfd::ghost;

/// 6 d x 48 d x 6 d, periodic along x and z, walls along y: 500 grains (a simple-cubic
/// lattice with jitter, 24 layers from 12 d up) settling in water; 2 x 16 x 2 fluid cells. The
/// "auto" decomposition cuts along y, through the suspension.
core::Scene suspension(const std::string& extra = "") {
  std::ostringstream s;
  s << R"([scene]
name = "mpi_suspension"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["6.0000001 d", "48 d", "6.0000001 d"]
periodic = [true, false, true]
gravity = [0.0, -9.81, 0.0]
[particles]
count = 500
diameter = "1 d"
diameter_std = 0.05
spacing_factor = 1.0
jitter = 0.05
region_lo = [0.0, "12 d", 0.0]
region_hi = ["6.0000001 d", "36.000001 d", "6.0000001 d"]
seed = 4
[particles.material]
density = 2500.0
youngs_modulus = 1e6
[contact]
restitution = 0.2
friction = 0.5
[fluid]
cells = [2, 16, 2]
density = 1000.0
viscosity = 1e-3
[coupling]
drag_law = "syamlal_obrien"
[time]
t_end = 1.0
dt_factor = 20
impact_velocity = 0.2
[output]
progress = "never"
)" << extra;
  return core::load_scene_text(s.str(), "mpi_suspension.toml", {});
}

/// Per grain (by id): x, v, f (9 values), gathered on the first process.
std::map<std::int64_t, std::array<double, 9>> grains(Dem& dem) {
  auto& p = dem.particles();
  auto x = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.x);
  auto v = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.v);
  auto f = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.f);
  auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), p.id);
  std::vector<double> values;
  std::vector<std::int64_t> ids;
  for (std::size_t i = 0; i < p.n; ++i) {
    ids.push_back(id(i));
    for (int c = 0; c < 3; ++c) values.push_back(x(i, c));
    for (int c = 0; c < 3; ++c) values.push_back(v(i, c));
    for (int c = 0; c < 3; ++c) values.push_back(f(i, c));
  }
  return test::gather_by_id<9>(ids, values);
}

/// The fluid's cell-centre velocity (3) and dynamic pressure of every cell, flattened.
std::vector<double> fluid_fields(Coupled& c) {
  const auto& g = c.fluid().grid();
  auto p = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.fluid().dynamic_pressure());
  std::array<decltype(Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.fluid().velocity(0))), 3> u{
      Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.fluid().velocity(0)),
      Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.fluid().velocity(1)),
      Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), c.fluid().velocity(2))};
  std::vector<double> out;
  for (int i = 0; i < g.n[0]; ++i)
    for (int j = 0; j < g.n[1]; ++j)
      for (int k = 0; k < g.n[2]; ++k) {
        for (int d = 0; d < 3; ++d) out.push_back(u[std::size_t(d)](i + G, j + G, k + G));
        out.push_back(p(i, j, k));
      }
  return out;
}

struct Outcome {
  std::map<std::int64_t, std::array<double, 9>> grains;
  std::vector<double> fluid;
  std::int64_t fluid_steps = 0, pressure_iterations = 0;
  double deposited = 0, grain_volume = 0;
};

Outcome run(const core::Scene& scene, int steps) {
  Dem dem(scene, dem::make_initial_particles(scene));
  Coupled c(scene, dem);
  for (int s = 0; s < steps; ++s) c.step();
  Outcome r;
  r.grains = grains(dem);
  r.fluid = fluid_fields(c);
  r.fluid_steps = c.stats().fluid_steps;
  r.pressure_iterations = c.stats().pressure_iterations;
  r.deposited = c.coupler().deposit_volume(dem.particles(), c.fluid());
  r.grain_volume = dem.solid_volume();
  EXPECT_EQ(dem.distributed(), parallel::world().size() > 1);
  return r;
}

Outcome serial_run(const core::Scene& scene, int steps) {
  return test::on_one_process([&] { return run(scene, steps); });
}

/// Largest difference of the grains' positions (over d), velocities and forces (over their
/// largest magnitude), and of the fluid fields (over their largest magnitude).
void expect_same(const Outcome& a, const Outcome& b, double tol) {
  if (!parallel::world().root()) return;  // the grains are gathered there
  ASSERT_EQ(a.grains.size(), b.grains.size());
  double dx = 0, dv = 0, df = 0, vmax = 0, fmax = 0;
  for (const auto& [id, g] : a.grains) {
    const auto it = b.grains.find(id);
    ASSERT_NE(it, b.grains.end()) << "grain " << id << " lost";
    for (int c = 0; c < 3; ++c) {
      dx = std::max(dx, std::fabs(g[std::size_t(c)] - it->second[std::size_t(c)]));
      dv = std::max(dv, std::fabs(g[std::size_t(3 + c)] - it->second[std::size_t(3 + c)]));
      df = std::max(df, std::fabs(g[std::size_t(6 + c)] - it->second[std::size_t(6 + c)]));
      vmax = std::max(vmax, std::fabs(g[std::size_t(3 + c)]));
      fmax = std::max(fmax, std::fabs(g[std::size_t(6 + c)]));
    }
  }
  ASSERT_EQ(a.fluid.size(), b.fluid.size());
  double du = 0, umax = 0, dp = 0, pmax = 0;
  for (std::size_t k = 0; k < a.fluid.size(); ++k) {
    const bool pressure = k % 4 == 3;
    (pressure ? dp : du) = std::max(pressure ? dp : du, std::fabs(a.fluid[k] - b.fluid[k]));
    (pressure ? pmax : umax) = std::max(pressure ? pmax : umax, std::fabs(a.fluid[k]));
  }
  std::printf("[ compare  ] |dx|/d %.2e, |dv|/vmax %.2e, |df|/fmax %.2e, fluid |du|/umax %.2e, |dp|/pmax %.2e\n",
                dx / 1e-3, dv / vmax, df / fmax, du / umax, dp / pmax);
  EXPECT_LT(dx / 1e-3, tol) << "positions";
  EXPECT_LT(dv / vmax, tol) << "velocities";
  EXPECT_LT(df / fmax, tol) << "forces";
  EXPECT_LT(du / umax, tol) << "fluid velocity";
  EXPECT_LT(dp / pmax, tol) << "pressure";
}

TEST(MpiCoupling, SettlingSuspensionMatchesOneProcess) {
  // 3000 DEM steps: tens of fluid steps (the grains start at rest and pick up speed, the
  // fluid's return flow with them); the cuts along y run through the suspension.
  const core::Scene scene = suspension();
  const Outcome one = serial_run(scene, 3000);
  const Outcome many = run(scene, 3000);
  EXPECT_GE(one.fluid_steps, 10);
  EXPECT_EQ(many.fluid_steps, one.fluid_steps);  // the fluid step is a global decision
  EXPECT_EQ(many.pressure_iterations, one.pressure_iterations);
  // The deposited volume is every grain's, whatever the process count.
  EXPECT_NEAR(many.deposited / many.grain_volume, 1.0, 1e-13);
  EXPECT_NEAR(one.deposited / one.grain_volume, 1.0, 1e-13);
  // Round-off: the cells' sums over grains run in another order (by process).
  expect_same(one, many, 1e-9);
}

TEST(MpiCoupling, GrainAndFluidMomentumIsConservedInAPeriodicBox) {
  // Every axis periodic, no gravity: 432 grains moving at 0.1 m/s along y set the water in
  // motion; nothing acts from outside, so grain + fluid momentum stays what it was
  // (coupling.conserve_momentum, the default, settles each fluid step's exchange).
  std::string text = R"([scene]
name = "mpi_cloud"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["8 d", "24 d", "8 d"]
periodic = [true, true, true]
gravity = [0.0, 0.0, 0.0]
[particles]
count = 432
diameter = "1 d"
spacing_factor = 1.3
jitter = 0.1
velocity = [0.0, 0.1, 0.0]
region_lo = [0.0, 0.0, 0.0]
region_hi = ["8 d", "24 d", "8 d"]
[particles.material]
density = 2500.0
youngs_modulus = 1e6
[contact]
restitution = 0.2
friction = 0.5
[fluid]
cells = [2, 6, 2]
density = 1000.0
viscosity = 1e-3
[coupling]
[time]
t_end = 1.0
dt_factor = 20
impact_velocity = 0.2
[output]
progress = "never"
)";
  const core::Scene scene = core::load_scene_text(text, "mpi_cloud.toml", {});
  Dem dem(scene, dem::make_initial_particles(scene));
  Coupled c(scene, dem);
  const auto p0 = c.total_momentum();
  double worst = 0;
  for (int s = 1; s <= 600; ++s) {
    c.step();
    if (s % 100 == 0) {
      const auto p = c.total_momentum();
      for (int a = 0; a < 3; ++a) worst = std::max(worst, std::fabs(p[std::size_t(a)] - p0[std::size_t(a)]));
    }
  }
  const double share = c.fluid_momentum()[1] / p0[1];
  if (parallel::world().root())
    std::printf("[ momentum ] fluid share %.3f, largest drift %.2e of the initial momentum\n", share, worst / p0[1]);
  EXPECT_GT(share, 0.05) << "the grains did not set the water in motion";
  EXPECT_LT(worst / std::fabs(p0[1]), 1e-10);
}

TEST(MpiCoupling, CheckpointRestartsOnOneProcess) {
  // 200 steps on this process count, a checkpoint (portable: grains by id, their coupling
  // fields, the fluid), restarted on one process for 200 more, against 400 steps on this
  // process count. The restart builds its list anew (round-off, not bit for bit).
  const core::Scene scene = suspension();
  // (parallel::world() is looked up each time: the serial restart below swaps the world.)
  // As a run does: the first process writes the file (its grains are gathered there), every
  // process reads it.
  const std::string path =
      ::testing::TempDir() + "mpi_coupling_" + std::to_string(parallel::world().size()) + ".bin";
  {
    Dem dem(scene, dem::make_initial_particles(scene));
    Coupled c(scene, dem);
    for (int s = 0; s < 200; ++s) c.step();
    io::Checkpoint out;
    dem.save_state(out);
    c.save_state(out);
    if (parallel::world().root()) io::write_checkpoint(path, out);
    parallel::world().sum(0.0);  // the file is complete before anyone reads it
  }
  const io::Checkpoint cp = io::read_checkpoint(path);
  const Outcome straight = run(scene, 400);
  const Outcome restarted = test::on_one_process([&] {
    Dem dem(scene, Dem::checkpoint_particles(cp));
    Coupled c(scene, dem);
    dem.restore_state(cp);
    c.restore_state(cp);
    for (int s = 0; s < 200; ++s) c.step();
    Outcome r;
    r.grains = grains(dem);
    r.fluid = fluid_fields(c);
    return r;
  });
  expect_same(straight, restarted, 1e-7);
  parallel::world().sum(0.0);
  if (parallel::world().root()) std::remove(path.c_str());
}

/// The coarse-grained frame of the suspension after `steps` steps (written by the first process
/// into `dir`, read back there).
io::GridFrame coarse_grained(const core::Scene& scene, int steps, const std::string& dir) {
  Dem dem(scene, dem::make_initial_particles(scene));
  Coupled c(scene, dem);
  for (int s = 0; s < steps; ++s) c.step();
  if (parallel::world().root()) std::filesystem::create_directories(dir);
  sim::CgOutput<Space> cg(scene, dir, false);
  cg.record(dem, &c);
  parallel::world().sum(0.0);  // the frame is written
  return parallel::world().root() ? io::read_grid_frame(dir + "/cg_000000.h5") : io::GridFrame{};
}

TEST(MpiCoupling, CoarseGrainedFieldsMatchOneProcess) {
  // 1500 steps: the suspension has settled onto the floor in part (contacts, stress) and still
  // moves above (strain rates, pore pressure). 2 d bins.
  for (const char* pairs : {"both", "once"}) {
    const core::Scene scene =
        suspension(std::string("[coarse_grain]\nbin = \"2 d\"\n[parallel]\nboundary_pairs = \"") + pairs + "\"\n");
    const std::string dir = ::testing::TempDir() + "mpi_cg_" + std::to_string(parallel::world().size());
    // Every process writes its own one-process reference: each in a folder of its own.
    const std::string mine = dir + "_serial_" + std::to_string(parallel::world().rank());
    const io::GridFrame one = test::on_one_process([&] { return coarse_grained(scene, 1500, mine); });
    const io::GridFrame many = coarse_grained(scene, 1500, dir + "_many");
    if (!parallel::world().root()) continue;
    ASSERT_EQ(one.cell_fields.size(), many.cell_fields.size());
    // Each difference over the largest value of its kind (a component near zero, such as the
    // horizontal velocity of grains settling along y, is round-off of the others' size).
    auto kind = [](const std::string& name) -> std::string {
      if (name.rfind("velocity_", 0) == 0) return "velocity";
      if (name.rfind("L_", 0) == 0) return "L";
      if (name.rfind("stress_", 0) == 0 || name == "pressure" || name == "shear_stress" ||
          name == "effective_normal_stress")
        return "stress";
      if (name.size() > 11 && name.compare(name.size() - 11, 11, "strain_rate") == 0) return "rate";
      return name;
    };
    std::map<std::string, double> scale;
    for (const auto& field : one.cell_fields)
      for (double x : field.data)
        if (std::isfinite(x)) scale[kind(field.name)] = std::max(scale[kind(field.name)], std::fabs(x));
    double worst = 0;
    std::string worst_field;
    int finite = 0, stressed = 0;
    for (std::size_t f = 0; f < one.cell_fields.size(); ++f) {
      const auto& a = one.cell_fields[f].data;
      const auto& b = many.cell_fields[f].data;
      ASSERT_EQ(a.size(), b.size());
      const double field_scale = scale[kind(one.cell_fields[f].name)];
      for (std::size_t k = 0; k < a.size(); ++k) {
        ASSERT_EQ(std::isfinite(a[k]), std::isfinite(b[k])) << one.cell_fields[f].name << " bin " << k;
        if (!std::isfinite(a[k])) continue;
        ++finite;
        if (one.cell_fields[f].name == "pressure" && a[k] > 0) ++stressed;
        const double d = field_scale > 0 ? std::fabs(a[k] - b[k]) / field_scale : 0.0;
        if (d > 1e-9 && std::getenv("SHOAL_DEBUG_CG"))
          std::printf("  %s bin %zu: %.6e vs %.6e (grains %.3f / %.3f)\n", one.cell_fields[f].name.c_str(), k, a[k], b[k],
                      one.cell_fields[2].data[k], many.cell_fields[2].data[k]);
        if (d > worst) {
          worst = d;
          worst_field = one.cell_fields[f].name;
        }
      }
    }
    std::printf("[ cg %-4s ] %d finite values (%d stressed bins), largest difference %.2e of the largest of its kind (%s)\n",
                pairs, finite, stressed, worst, worst_field.c_str());
    EXPECT_GT(stressed, 10) << "the settled part carries stress";
    EXPECT_LT(worst, 1e-9) << pairs;
  }
}

}  // namespace
}  // namespace shoal::coupling

int main(int argc, char** argv) { return shoal::test::mpi_test_main(argc, argv); }
