#include "sim/run.hpp"

#include <cmath>
#include <csignal>
#include <filesystem>

#include "dem/dem_system.hpp"
#include "io/atomic_file.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "parallel/decomposition.hpp"
#include "shoal/version.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

using ExecSpace = Kokkos::DefaultExecutionSpace;

}  // namespace

nlohmann::json runtime_info() {
  nlohmann::json j;
  j["shoal_version"] = shoal::version_string;
  j["git_commit"] = shoal::git_commit;
  j["kokkos_version"] = shoal::kokkos_version_string();
  j["backends"] = shoal::enabled_backends();
  j["default_backend"] = ExecSpace::name();
  j["threads"] = ExecSpace().concurrency();
  j["host_threads"] = Kokkos::DefaultHostExecutionSpace().concurrency();
  const bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, ExecSpace::memory_space>::accessible;
  j["device"] = host ? "host (CPU)" : std::string(ExecSpace::memory_space::name());
  j["mpi"] = parallel::built_with_mpi();
  j["ranks"] = parallel::world().size();
  // Where MPI reads a distributed run's send and receive buffers (parallel/view_exchange.hpp).
  j["mpi_buffers"] = host ? "host memory, in place"
                          : (parallel::device_aware_mpi() ? "device memory, direct (SHOAL_DEVICE_AWARE_MPI)"
                                                          : "device memory, through host copies");
  return j;
}

StopSignals::StopSignals() {
  g_stop_signal = 0;
  previous_int_ = std::signal(SIGINT, on_stop_signal);
  previous_term_ = std::signal(SIGTERM, on_stop_signal);
  installed_ = true;
}

void StopSignals::release() {
  if (!installed_) return;
  std::signal(SIGINT, previous_int_);
  std::signal(SIGTERM, previous_term_);
  installed_ = false;
}

bool StopSignals::requested() const { return g_stop_signal != 0; }

nlohmann::json summary_head(const core::Scene& scene, double setup_s, double loop_s, double loop_output_s,
                            double output_s) {
  nlohmann::json j = runtime_info();
  j["scene"] = scene.name;
  j["scene_file"] = scene.file;
  j["backend"] = ExecSpace::name();
  // The outputs before and after the time loop (the first frame and log row, the last
  // checkpoint) are outside loop_s; those inside it are not stepping.
  j["wall_time_s"] = setup_s + loop_s + (output_s - loop_output_s);
  j["setup_time_s"] = setup_s;
  j["stepping_time_s"] = std::max(loop_s - loop_output_s, 1e-12);
  j["output_time_s"] = output_s;
  return j;
}

nlohmann::json describe_scene(const core::Scene& scene) {
  nlohmann::json j;
  if (!scene.has_particles) {
    const auto& f = scene.fluid;
    const double cells = double(f.cells[0]) * f.cells[1] * f.cells[2];
    j["scene"] = scene.name;
    j["n_particles"] = 0;
    j["fluid_cells"] = cells;
    j["fluid_spacing_m"] = {(scene.hi[0] - scene.lo[0]) / f.cells[0], (scene.hi[1] - scene.lo[1]) / f.cells[1],
                            (scene.hi[2] - scene.lo[2]) / f.cells[2]};
    // 17 ghosted staggered arrays plus the multigrid hierarchy (about 1/7 more).
    j["memory_estimate_bytes"] = cells * 8.0 * (17 + 11 * 8.0 / 7.0);
    j["physics"] = {{"fluid", true}, {"particles", false}, {"limiter", f.limiter}};
    j["dt_source"] = "adaptive: fluid.cfl and fluid.viscous_number";
    return j;
  }
  const auto& p = scene.particles;
  const auto n = static_cast<std::size_t>(p.count);
  j["scene"] = scene.name;
  j["n_particles"] = n;
  j["dt_s"] = scene.time.dt;
  j["dt_source"] = scene.time.dt_given ? "time.dt" : "contact_time / time.dt_factor";
  j["contact_time_s"] = scene.time.contact_time;
  j["contact_time_pair"] = scene.time.contact_time_pair;
  j["contact_time_impact_velocity_m_per_s"] = scene.time.impact_velocity;
  j["stability_limit_dt_s"] = scene.time.stability_limit;
  j["steps_estimate"] = static_cast<long long>(std::ceil(scene.time.t_end / scene.time.dt));
  // ~5 listed neighbours per grain in a dense bed (half list), 16 B each with its spring.
  // Rolling springs: 12 B more per listed pair and per grain-wall pair.
  const double rolling_springs = scene.contact.rolling_model == "spring" ? 1.0 : 0.0;
  const double per_particle = dem::ParticleSet<Kokkos::HostSpace>::bytes_per_particle() + 12 +
                              12.0 * (1 + rolling_springs) * static_cast<double>(scene.walls.size()) + 4 +
                              5 * (16 + 12 * rolling_springs) + 12;
  j["memory_estimate_bytes"] = per_particle * static_cast<double>(n);
  nlohmann::json physics = nlohmann::json::object();
  physics["contact"] = scene.contact.model + " (damping " + scene.contact.damping + ")";
  physics["gravity"] = scene.gravity;
  // On when [contact] sets it or a specimen's preparation aids use it (while they are on).
  const bool aided_rolling = (scene.triaxial.enabled && scene.triaxial.preparation &&
                              scene.triaxial.preparation_rolling_friction > 0) ||
                             (scene.contact.aids_until > 0 && scene.contact.aid_rolling_friction > 0);
  if (scene.contact.aids_until > 0)
    physics["preparation_aids"] = {{"friction", scene.contact.aid_friction},
                                   {"rolling_friction", scene.contact.aid_rolling_friction},
                                   {"until_s", scene.contact.aids_until}};
  if (scene.contact.rolling_friction > 0 || aided_rolling)
    physics["rolling_resistance"] = scene.contact.rolling_model + (scene.contact.rolling_friction > 0 ? "" : " (preparation aids only)");
  else
    physics["rolling_resistance"] = false;
  physics["fluid"] = scene.fluid.enabled;
  physics["periodic"] = scene.periodic;
  nlohmann::json walls = nlohmann::json::array();
  for (const auto& w : scene.walls) {
    nlohmann::json wj = {{"name", w.name}, {"kind", w.kind}, {"axis", std::string(1, "xyz"[w.axis])},
                         {"position_m", w.position}, {"friction", w.friction}};
    if (w.is_gate()) wj["gate"] = {{"open_time_s", w.open_time}, {"mode", w.open_mode}};
    walls.push_back(wj);
  }
  physics["walls"] = walls;
  j["physics"] = physics;
  j["integrator"] = scene.time.integrator;
  return j;
}

nlohmann::json run_scene(const core::Scene& scene, const RunOptions& options) {
  namespace fs = std::filesystem;
  const fs::path out(options.out_dir);
  fs::create_directories(out);
  const bool restart = !options.restart.empty();
  const bool root = parallel::world().root();
  if (parallel::world().size() > 1) {
    // The layout first, then what runs over several processes so far: DEM scenes with walls,
    // gates and the runout, dry or coupled to a fluid, and fluid-only scenes (the fluid grid is
    // whole on every process; the hypre pressure solve splits it over them). Either exits 2,
    // naming the key or the section, on every process.
    if (scene.has_particles) parallel::choose_grid(scene, parallel::world().size());
    std::string missing;
    if (scene.shear_cell.enabled) missing = "[shear_cell]";
    else if (scene.triaxial.enabled) missing = "[triaxial]";
    else if (scene.preparation.enabled) missing = "[preparation]";
    else if (scene.permeability.enabled) missing = "[permeability]";
    if (!missing.empty())
      throw core::SceneError("shoal::scene: " + scene.file + ": " + missing +
                             " does not run over several processes yet (mpirun -np " +
                             std::to_string(parallel::world().size()) + "); run it on one process");
  }
  // A rerun into the same folder must not leave frames of the previous run beside the new ones
  // (a restart continues them).
  for (const auto& entry : fs::directory_iterator(out)) {
    if (restart || !root) break;
    const std::string name = entry.path().filename().string();
    const bool ours = (name.rfind("particles_", 0) == 0 || name.rfind("fields_", 0) == 0 ||
                       name.rfind("cg_", 0) == 0) &&
                      entry.path().extension() == ".h5";
    if (ours || name == "particles.xmf" || name == "fields.xmf" || name == "cg.xmf" || name == "summary.json" ||
        name == "timeseries.csv" || name == "probes.csv" || name == "cg_probes.csv" || name == "checkpoint.bin" ||
        name == "triaxial.csv")
      fs::remove(entry.path());
  }
  if (root) io::write_text_file_atomic((out / "scene.resolved.toml").string(), scene.resolved_toml);
  if (!scene.has_particles) {
    if (restart) throw std::runtime_error("shoal: --restart continues particle (DEM or CFD-DEM) runs; a fluid-only scene has no checkpoint");
    return run_fluid_scene(scene, options);
  }

  Simulation<ExecSpace> simulation(scene, options);
  return simulation.run();
}

}  // namespace shoal::sim
