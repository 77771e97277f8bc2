// `shoal run` for a fluid-only scene ([fluid] without [particles]): the
// volume-averaged Navier-Stokes solver alone, with the same results contract as
// a particle run (scene.resolved.toml, summary.json, timeseries.csv, fields_*.h5 +
// fields.xmf for ParaView).
#include <Kokkos_Timer.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "cfd/fluid_solver.hpp"
#include "coupling/coupler.hpp"
#include "core/progress.hpp"
#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"
#include "io/xdmf.hpp"
#include "parallel/communicator.hpp"
#include "sim/run.hpp"

namespace shoal::sim {

nlohmann::json run_fluid_scene(const core::Scene& scene, const RunOptions& options) {
  using ExecSpace = Kokkos::DefaultExecutionSpace;
  namespace fs = std::filesystem;
  const fs::path out(options.out_dir);
  Kokkos::Timer setup_timer;
  const cfd::Grid grid = fluid_grid(scene);
  cfd::FluidSolver<ExecSpace> solver(ExecSpace(), grid, fluid_settings(scene));
  if (scene.fluid.initial == "taylor_green") {
    // u = U sin(kx x) cos(ky y), v = -U (kx/ky) cos(kx x) sin(ky y) over one period of the box.
    const double kx = 2 * shoal::pi / (scene.hi[0] - scene.lo[0]), ky = 2 * shoal::pi / (scene.hi[1] - scene.lo[1]);
    const double x0 = scene.lo[0], y0 = scene.lo[1];
    solver.set_velocity([=](int axis, double x, double y, double) {
      if (axis == 0) return std::sin(kx * (x - x0)) * std::cos(ky * (y - y0));
      if (axis == 1) return -(kx / ky) * std::cos(kx * (x - x0)) * std::sin(ky * (y - y0));
      return 0.0;
    });
  }
  const double setup_s = setup_timer.seconds();

  // Files are written by the root process only.
  const bool root = parallel::world().root();
  std::ofstream csv;
  if (root) {
    csv.open(out / "timeseries.csv", std::ios::trunc);
    if (!csv) throw std::runtime_error("shoal::io: cannot write " + (out / "timeseries.csv").string());
    csv << "time,step,dt,kinetic_energy,pressure_iterations,pressure_residual,continuity_residual,max_du_dt\n";
  }
  csv << std::setprecision(10);

  io::XdmfGridSeries xdmf((out / "fields.xmf").string());
  int frames = 0;
  double output_s = 0;
  auto write_fields = [&]() {
    Kokkos::Timer t;
    char name[64];
    std::snprintf(name, sizeof name, "fields_%06d.h5", frames++);
    const io::GridFrame frame = solver.grid_frame();
    if (root) {
      io::write_grid_frame((out / name).string(), frame);
      xdmf.add(name, frame);
      xdmf.write();
    }
    output_s += t.seconds();
  };
  // Host copy of u for the steady-state rate (a separate allocation: a host mirror would alias).
  using HostField = Kokkos::View<double***, Kokkos::LayoutRight, Kokkos::HostSpace>;
  const auto ext = solver.velocity(0).layout();
  std::array<HostField, 3> previous;
  for (int d = 0; d < 3; ++d) {
    previous[d] = HostField("previous", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
    Kokkos::deep_copy(previous[d], solver.velocity(d));
  }
  double t_previous = 0, rate = std::numeric_limits<double>::infinity();
  auto velocity_rate = [&]() {
    double change = 0;
    for (int d = 0; d < 3; ++d) {
      HostField now("now", ext.dimension[0], ext.dimension[1], ext.dimension[2]);
      Kokkos::deep_copy(now, solver.velocity(d));
      for (std::size_t i = 0; i < now.size(); ++i) change = std::max(change, std::fabs(now.data()[i] - previous[d].data()[i]));
      Kokkos::deep_copy(previous[d], now);
    }
    const double r = change / std::max(solver.time() - t_previous, 1e-300);
    t_previous = solver.time();
    return r;
  };

  write_fields();
  const double t_end = scene.time.t_end;
  const double log_interval = scene.output.log_interval;
  const double field_interval = scene.fluid.field_interval;
  double next_log = log_interval, next_field = field_interval > 0 ? field_interval : t_end * 2;
  StopSignals stop;
  core::Progress progress(options.quiet || !root ? "never" : scene.output.progress, t_end);
  std::string stopped_by = "t_end";
  long iterations = 0;
  double worst_continuity = 0, last_residual = 0;
  bool all_converged = true;
  const double output_before_loop = output_s;
  Kokkos::Timer run_timer;
  while (solver.time() < t_end * (1 - 1e-12)) {
    const double dt = std::min(solver.stable_dt(), t_end - solver.time());
    const cfd::FluidStepInfo info = solver.step(dt);
    iterations += info.pressure_iterations;
    worst_continuity = std::max(worst_continuity, info.continuity_residual);
    last_residual = info.pressure_residual;
    all_converged = all_converged && info.converged;
    if (!info.converged && !options.quiet)
      std::fprintf(stderr, "[shoal] warning: pressure solve stopped at relative residual %.2e (step %ld)\n",
                   info.pressure_residual, solver.steps());
    const bool last_step = solver.time() >= t_end * (1 - 1e-12);
    if (solver.time() >= next_log || last_step) {
      Kokkos::Timer t;
      rate = velocity_rate();
      const double kinetic = solver.kinetic_energy();
      if (root) {
        csv << solver.time() << ',' << solver.steps() << ',' << dt << ',' << kinetic << ','
            << info.pressure_iterations << ',' << info.pressure_residual << ',' << info.continuity_residual << ','
            << rate << '\n';
        csv.flush();
      }
      output_s += t.seconds();
      next_log += log_interval;
      if (scene.fluid.steady_rate > 0 && rate < scene.fluid.steady_rate) stopped_by = "steady";
    }
    if (solver.time() >= next_field && !last_step) {
      write_fields();
      next_field += field_interval;
    }
    progress.update(solver.time(), solver.steps());
    if (parallel::world().any(stop.requested())) stopped_by = "interrupted";
    if (stopped_by != "t_end") break;
  }
  const double run_s = run_timer.seconds();
  const double loop_output_s = output_s - output_before_loop;
  stop.release();
  write_fields();
  progress.finish(solver.time(), solver.steps(), stopped_by);

  nlohmann::json j = summary_head(scene, setup_s, run_s, loop_output_s, output_s);
  const double stepping_s = j["stepping_time_s"].get<double>();
  j["fluid_cells"] = grid.cells();
  j["grid"] = {{"cells", grid.n}, {"spacing_m", grid.h}, {"origin_m", grid.lo}};
  j["steps"] = solver.steps();
  j["simulated_time_s"] = solver.time();
  j["cell_steps_per_second"] = double(grid.cells()) * double(solver.steps()) / stepping_s;
  j["pressure_iterations_per_step"] = solver.steps() > 0 ? double(iterations) / double(solver.steps()) : 0.0;
  j["pressure_solver"] = scene.fluid.pressure_solver;
  j["pressure_converged_every_step"] = all_converged;
  j["pressure_residual_last"] = last_residual;
  j["continuity_residual_max_per_s"] = worst_continuity;
  j["kinetic_energy_final_J"] = solver.kinetic_energy();
  j["max_du_dt_final"] = rate;
  j["stopped_by"] = stopped_by;
  j["frames"] = frames;
  if (root) io::write_text_file_atomic((out / "summary.json").string(), j.dump(2) + "\n");
  return j;
}

}  // namespace shoal::sim
