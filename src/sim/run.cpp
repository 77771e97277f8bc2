#include "sim/run.hpp"

#include <Kokkos_Timer.hpp>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>

#include "analysis/deposit.hpp"
#include "analysis/grain_stress.hpp"
#include "core/progress.hpp"
#include "dem/dem_system.hpp"
#include "cfd/fluid_solver.hpp"
#include "coupling/coupled_system.hpp"
#include "dem/packing.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5_io.hpp"
#include "io/xdmf.hpp"
#include "kernels/drag/drag_laws.hpp"
#include "kernels/kokkos_compat.hpp"
#include "shoal/version.hpp"
#include "sim/cg_output.hpp"
#include "sim/probes.hpp"
#include "sim/shear_cell.hpp"
#include "sim/triaxial.hpp"

namespace shoal::sim {

namespace {

volatile std::sig_atomic_t g_stop_signal = 0;
extern "C" void on_stop_signal(int sig) { g_stop_signal = sig; }

using ExecSpace = Kokkos::DefaultExecutionSpace;

io::ParticleFrame make_frame(const dem::HostParticles& h, double time, std::int64_t step,
                             const std::string& scene_name) {
  io::ParticleFrame f;
  f.time = time;
  f.step = step;
  f.n = h.size();
  f.reals.push_back({"position", 3, h.position});
  f.reals.push_back({"velocity", 3, h.velocity});
  f.reals.push_back({"angular_velocity", 3, h.angular_velocity});
  f.reals.push_back({"radius", 1, h.radius});
  std::vector<double> speed(h.size());
  for (std::size_t i = 0; i < h.size(); ++i)
    speed[i] = std::sqrt(h.velocity[3 * i] * h.velocity[3 * i] + h.velocity[3 * i + 1] * h.velocity[3 * i + 1] +
                         h.velocity[3 * i + 2] * h.velocity[3 * i + 2]);
  f.reals.push_back({"speed", 1, std::move(speed)});
  f.ints.push_back({"id", 1, h.id});
  f.attributes["scene"] = scene_name;
  f.attributes["shoal_version"] = shoal::version_string;
  return f;
}

std::string csv_header(const std::vector<std::string>& walls, bool runout, bool fluid) {
  std::string s =
      "time_s,step,kinetic_translational_J,kinetic_rotational_J,potential_gravity_J,"
      "potential_elastic_J,total_energy_J,coordination,contacts,max_overlap_ratio,max_speed_m_per_s,"
      "neighbor_rebuilds";
  for (const auto& w : walls) s += ",wall_" + w + "_fx_N,wall_" + w + "_fy_N,wall_" + w + "_fz_N";
  if (runout) s += ",front_position_m,deposit_height_m";
  if (fluid)
    s += ",drag_mean_N,drag_max_N,pressure_force_mean_N,pressure_force_max_N,contact_force_mean_N,"
         "contact_force_max_N,fluid_kinetic_energy_J";
  return s + "\n";
}

std::string csv_row(double t, std::int64_t step, const dem::Diagnostics& d, int rebuilds,
                    const analysis::DepositProfile* deposit, const dem::HydroDiagnostics* hydro = nullptr,
                    double fluid_kinetic = 0) {
  std::ostringstream s;
  s << std::setprecision(10) << t << ',' << step << ',' << d.kinetic_translational << ','
    << d.kinetic_rotational << ',' << d.potential_gravity << ',' << d.potential_elastic << ','
    << d.total_energy() << ',' << d.coordination << ',' << d.contacts << ',' << d.max_overlap_ratio
    << ',' << d.max_speed << ',' << rebuilds;
  for (const auto& f : d.wall_force) s << ',' << f[0] << ',' << f[1] << ',' << f[2];
  if (deposit) s << ',' << deposit->front << ',' << deposit->height;
  if (hydro)
    s << ',' << hydro->drag_mean << ',' << hydro->drag_max << ',' << hydro->pressure_mean << ','
      << hydro->pressure_max << ',' << hydro->contact_mean << ',' << hydro->contact_max << ',' << fluid_kinetic;
  s << '\n';
  return s.str();
}

nlohmann::json diagnostics_json(const dem::Diagnostics& d, const std::vector<std::string>& walls) {
  nlohmann::json j;
  j["kinetic_energy_J"] = d.kinetic();
  j["kinetic_translational_J"] = d.kinetic_translational;
  j["kinetic_rotational_J"] = d.kinetic_rotational;
  j["potential_gravity_J"] = d.potential_gravity;
  j["potential_elastic_J"] = d.potential_elastic;
  j["total_energy_J"] = d.total_energy();
  j["coordination"] = d.coordination;
  j["contacts"] = d.contacts;
  j["max_overlap_ratio"] = d.max_overlap_ratio;
  j["max_speed_m_per_s"] = d.max_speed;
  nlohmann::json wf = nlohmann::json::object();
  for (std::size_t k = 0; k < walls.size() && k < d.wall_force.size(); ++k)
    wf[walls[k]] = {d.wall_force[k][0], d.wall_force[k][1], d.wall_force[k][2]};
  j["wall_force_N"] = wf;
  return j;
}

/// Packing fraction sum V_p / V over grains whose centres lie in [lo, hi] (minus a margin).
double packing_fraction(const dem::HostParticles& h, const std::array<double, 3>& lo,
                        const std::array<double, 3>& hi, double margin) {
  double volume = 1, solid = 0;
  for (std::size_t a = 0; a < 3; ++a) volume *= hi[a] - lo[a] - 2 * margin;
  for (std::size_t i = 0; i < h.size(); ++i) {
    bool inside = true;
    for (std::size_t a = 0; a < 3; ++a) {
      const double x = h.position[3 * i + a];
      inside = inside && x >= lo[a] + margin && x <= hi[a] - margin;
    }
    if (inside) solid += 4.0 / 3.0 * M_PI * h.radius[i] * h.radius[i] * h.radius[i];
  }
  return volume > 0 ? solid / volume : 0.0;
}

nlohmann::json preparation_json(const dem::HostParticles& h, const core::Scene& scene, int phase, double t_trim,
                                std::size_t trimmed, int frames) {
  const auto& prep = scene.preparation;
  nlohmann::json j;
  j["completed"] = phase == 1;
  j["t_trim_s"] = t_trim;
  j["trimmed_grains"] = trimmed;
  j["n_particles"] = h.size();
  // The study's definition: N V_p over the nominal column volume (grains' centres inside it).
  j["packing_fraction"] = packing_fraction(h, prep.region_lo, prep.region_hi, 0.0);
  j["packing_fraction_bulk"] = packing_fraction(h, prep.region_lo, prep.region_hi, prep.bulk_margin);
  j["bulk_margin_m"] = prep.bulk_margin;
  j["packing_region_lo_m"] = prep.region_lo;
  j["packing_region_hi_m"] = prep.region_hi;
  char name[64];
  std::snprintf(name, sizeof name, "particles_%06d.h5", frames - 1);
  j["packing_file"] = frames > 0 ? name : "";
  return j;
}

/// Darcy permeability of a fixed bed: k = mu_f U dx / (p'_lower - p'_upper), U the inflow's
/// superficial velocity, beside Kozeny-Carman and the drag law's own prediction.
nlohmann::json permeability_json(const core::Scene& scene, const coupling::CoupledSystem<ExecSpace>& coupled,
                                 const dem::HostParticles& grains) {
  const auto& pm = scene.permeability;
  std::array<double, 3> lo{}, hi{};
  for (const auto& p : scene.probes) {
    if (p.name == pm.lower) lo = p.position;
    if (p.name == pm.upper) hi = p.position;
  }
  const auto s = coupled.sample({lo, hi});
  const auto a = std::size_t(pm.axis);
  const double U = scene.fluid.faces[2 * a].velocity[a];
  const double mu = scene.fluid.viscosity, rho = scene.fluid.density;
  const double dx = hi[a] - lo[a];
  const double dp = s[0].excess_pressure - s[1].excess_pressure;
  const double gradient = dp / dx;
  const double n = 0.5 * (s[0].fluid_fraction + s[1].fluid_fraction);
  double d = 0;
  for (double r : grains.radius) d += 2 * r / double(std::max<std::size_t>(grains.size(), 1));
  const double k = mu * U / gradient;
  const double k_kc = d * d * n * n * n / (180 * (1 - n) * (1 - n));
  const double k_law = mu * U / drag::bed_pressure_gradient(coupled.coupler().settings().law, n, U, d, rho, mu);
  nlohmann::json j;
  j["permeability_m2"] = k;
  j["porosity"] = n;
  j["superficial_velocity_m_per_s"] = U;
  j["pressure_gradient_Pa_per_m"] = gradient;
  j["reynolds_number"] = rho * U * d / mu;
  j["mean_diameter_m"] = d;
  j["permeability_kozeny_carman_m2"] = k_kc;
  j["permeability_drag_law_m2"] = k_law;
  j["drag_law"] = scene.coupling.drag_law;
  j["definition"] =
      "k = mu_f U dx / (p'_lower - p'_upper) between the probes (U the superficial inflow velocity); porosity = "
      "mean fluid fraction at the probes; Kozeny-Carman d^2 n^3/(180 (1-n)^2); drag law: mu_f U / "
      "((1-n) DgA(n, U/n) U / n^2)";
  return j;
}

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

nlohmann::json summary_head(const core::Scene& scene, double setup_s, double run_s, double output_s) {
  nlohmann::json j = runtime_info();
  j["scene"] = scene.name;
  j["scene_file"] = scene.file;
  j["backend"] = ExecSpace::name();
  j["wall_time_s"] = setup_s + run_s;
  j["setup_time_s"] = setup_s;
  j["stepping_time_s"] = std::max(run_s - output_s, 1e-12);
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
  // A rerun into the same folder must not leave frames of the previous run beside the new ones
  // (a restart continues them).
  for (const auto& entry : fs::directory_iterator(out)) {
    if (restart) break;
    const std::string name = entry.path().filename().string();
    const bool ours = (name.rfind("particles_", 0) == 0 || name.rfind("fields_", 0) == 0 ||
                       name.rfind("cg_", 0) == 0) &&
                      entry.path().extension() == ".h5";
    if (ours || name == "particles.xmf" || name == "fields.xmf" || name == "cg.xmf" || name == "summary.json" ||
        name == "timeseries.csv" || name == "probes.csv" || name == "cg_probes.csv" || name == "checkpoint.bin" ||
        name == "triaxial.csv")
      fs::remove(entry.path());
  }
  io::write_text_file_atomic((out / "scene.resolved.toml").string(), scene.resolved_toml);
  if (!scene.has_particles) {
    if (restart) throw std::runtime_error("shoal: --restart continues particle (DEM or CFD-DEM) runs; a fluid-only scene has no checkpoint");
    return run_fluid_scene(scene, options);
  }

  Kokkos::Timer setup_timer;
  io::Checkpoint checkpoint;
  if (restart) checkpoint = io::read_checkpoint(options.restart);
  // A packing file's grain-grain springs come with its grains (untiled packings only).
  io::ContactTable springs;
  const dem::HostParticles initial = restart ? dem::DemSystem<ExecSpace>::checkpoint_particles(checkpoint)
                                             : dem::make_initial_particles(scene, &springs);
  dem::DemSystem<ExecSpace> system(scene, initial);
  std::size_t seeded_springs = 0;
  if (springs.size() > 0) seeded_springs = system.seed_contact_springs(springs);
  springs = io::ContactTable{};  // seeded: the host copy is not needed for the rest of the run
  // CFD-DEM: the fluid steps first, the grains follow in DEM substeps with its fields frozen.
  std::unique_ptr<coupling::CoupledSystem<ExecSpace>> coupled;
  if (scene.coupling.enabled) coupled = std::make_unique<coupling::CoupledSystem<ExecSpace>>(scene, system);
  cfd::FluidSolver<ExecSpace>* fluid = coupled ? &coupled->fluid() : nullptr;
  if (restart) {
    if (checkpoint.has("fluid.time") != bool(coupled))
      throw std::runtime_error("shoal: the checkpoint " + options.restart + " was not written by this kind of scene");
    system.restore_state(checkpoint);
    if (coupled) coupled->restore_state(checkpoint);
    // The tables go on from the checkpoint's time: rows logged after it (a run killed without
    // its exit checkpoint restarts from the last frame's) are dropped, not logged twice.
    const double t_ckpt = system.time() + 0.5 * scene.time.dt;
    for (const char* table : {"timeseries.csv", "probes.csv", "cg_probes.csv", "triaxial.csv"}) {
      const std::size_t dropped = io::trim_csv_rows_after((out / table).string(), t_ckpt);
      if (dropped > 0 && !options.quiet)
        std::fprintf(stderr, "[shoal] restart: %zu rows of %s after t = %.6g s dropped (logged after the checkpoint)\n",
                     dropped, table, system.time());
    }
  }
  io::XdmfGridSeries fields_xdmf((out / "fields.xmf").string());
  int field_frames = 0;
  std::unique_ptr<CgOutput<ExecSpace>> cg;
  if (scene.coarse_grain.enabled) cg = std::make_unique<CgOutput<ExecSpace>>(scene, out.string(), restart);
  std::unique_ptr<ShearCell<ExecSpace>> shear;
  if (scene.shear_cell.enabled) shear = std::make_unique<ShearCell<ExecSpace>>(scene, system, restart);
  std::unique_ptr<Triaxial<ExecSpace>> triaxial;
  if (scene.triaxial.enabled)
    triaxial = std::make_unique<Triaxial<ExecSpace>>(scene, system, (out / "triaxial.csv").string(), restart);
  if (restart) {
    if (cg) cg->restore(checkpoint);
    if (shear) shear->restore(checkpoint);
    if (triaxial) triaxial->restore(checkpoint, system);
  }
  const double setup_s = setup_timer.seconds();

  const auto& walls = system.wall_names();
  std::ofstream csv(out / "timeseries.csv", restart ? std::ios::app : std::ios::trunc);
  if (!csv) throw std::runtime_error("shoal::io: cannot write " + (out / "timeseries.csv").string());
  if (!restart) csv << csv_header(walls, scene.runout.enabled, scene.coupling.enabled);
  const auto& ro = scene.runout;
  analysis::DepositProfile deposit;

  io::XdmfParticleSeries xdmf((out / "particles.xmf").string());
  int frames = 0;
  double output_s = 0;
  auto write_frame = [&]() {
    Kokkos::Timer t;
    char name[64];
    std::snprintf(name, sizeof name, "particles_%06d.h5", frames++);
    io::ParticleFrame frame = make_frame(system.to_host(), system.time(), system.steps(), scene.name);
    if (fluid) frame.reals.push_back({"drag_force", 3, system.drag_forces_host()});
    {
      // The contact stress moments, for `shoal analyze` (rows in to_host()'s order).
      auto hs = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), analysis::grain_stress(system));
      std::vector<double> flat(hs.extent(0) * 6);
      for (std::size_t i = 0; i < hs.extent(0); ++i)
        for (std::size_t c = 0; c < 6; ++c) flat[6 * i + c] = hs(i, c);
      frame.reals.push_back({"stress_moment", 6, std::move(flat)});
    }
    io::write_particle_frame((out / name).string(), frame);
    xdmf.add(name, frame);
    xdmf.write();
    if (fluid) {
      char fname[64];
      std::snprintf(fname, sizeof fname, "fields_%06d.h5", field_frames++);
      const io::GridFrame grid = fluid->grid_frame();
      io::write_grid_frame((out / fname).string(), grid);
      fields_xdmf.add(fname, grid);
      fields_xdmf.write();
    }
    output_s += t.seconds();
  };
  // Probes: the early window opens with the first gate (or at t = 0), the late one is the run's second half.
  double first_gate = std::numeric_limits<double>::infinity();
  for (const auto& w : scene.walls) first_gate = std::min(first_gate, w.open_time);
  // Fluid probes (a dry scene's [[probe]]s serve the coarse-graining only).
  ProbeLog probes(coupled ? scene.probes : std::vector<core::ProbeSpec>{}, (out / "probes.csv").string(), std::isfinite(first_gate) ? first_gate : 0.0, 0.1,
                  0.5 * scene.time.t_end, restart);
  if (restart && !probes.empty()) probes.restore(checkpoint);
  auto log_row = [&]() {
    Kokkos::Timer t;
    const dem::Diagnostics d = system.diagnostics();
    if (coupled && !probes.empty()) probes.record(system.time(), coupled->sample(probes.points()));
    if (coupled && !scene.particles.fixed) coupled->sample_lubrication();
    if (ro.enabled) deposit = analysis::deposit_profile(system, ro.flow_axis, ro.up_axis, ro.bin, ro.packing, ro.threshold, ro.median_bins);
    dem::HydroDiagnostics hd;
    if (fluid) hd = system.hydro_diagnostics();
    csv << csv_row(system.time(), system.steps(), d, system.rebuilds(), ro.enabled ? &deposit : nullptr,
                   fluid ? &hd : nullptr, fluid ? fluid->kinetic_energy() : 0.0);
    csv.flush();
    output_s += t.seconds();
    return d;
  };

  const auto& ts = scene.time;
  const double dt = ts.dt;
  const std::int64_t total_steps = static_cast<std::int64_t>(std::ceil(ts.t_end / dt - 1e-9));
  const std::int64_t log_every = std::max<std::int64_t>(1, std::llround(scene.output.log_interval / dt));
  const std::int64_t frame_every =
      scene.output.interval > 0 ? std::max<std::int64_t>(1, std::llround(scene.output.interval / dt)) : 0;
  const std::int64_t cg_every =
      cg && scene.coarse_grain.interval > 0 ? std::max<std::int64_t>(1, std::llround(scene.coarse_grain.interval / dt))
                                            : 0;
  auto record_cg = [&]() {
    Kokkos::Timer t;
    cg->record(system, coupled.get());
    output_s += t.seconds();
  };

  if (restart) {
    // Frames continue their numbering; the XDMF series lists the earlier ones again.
    frames = static_cast<int>(checkpoint.integer("run.frames"));
    field_frames = static_cast<int>(checkpoint.integer("run.field_frames"));
    for (int k = 0; k < frames; ++k) {
      char name[64];
      std::snprintf(name, sizeof name, "particles_%06d.h5", k);
      if (fs::exists(out / name)) xdmf.add(name, io::read_particle_frame((out / name).string()));
    }
    for (int k = 0; k < field_frames; ++k) {
      char name[64];
      std::snprintf(name, sizeof name, "fields_%06d.h5", k);
      if (fs::exists(out / name)) fields_xdmf.add(name, io::read_grid_frame((out / name).string()));
    }
    if (frames > 0) xdmf.write();
    if (field_frames > 0) fields_xdmf.write();
  } else {
    if (scene.output.particles) write_frame();
    if (cg) record_cg();
  }
  dem::Diagnostics last = restart ? system.diagnostics() : log_row();

  StopSignals stop;
  core::Progress progress(options.quiet ? "never" : scene.output.progress, ts.t_end);
  std::string stopped_by = "t_end";
  std::string failure;  // why the run stopped early on bad numbers (empty: it did not)
  // Preparation: settle -> trim -> settle again -> stop ("prepared").
  const auto& prep = scene.preparation;
  // Runout at rest: front within still_front_tolerance (default two bins) and height within 1% for stop_when_still seconds
  // (robust to the few grains that roll on without rolling resistance).
  double still_since = -1, still_front = 0, still_height = 0;
  int prep_phase = 0;
  double t_trim = -1;
  std::size_t trimmed = 0;
  if (restart) {
    const auto& o = checkpoint.array("run.observers");
    still_since = o.at(0);
    still_front = o.at(1);
    still_height = o.at(2);
    t_trim = o.at(3);
    prep_phase = static_cast<int>(checkpoint.integer("run.prep_phase"));
    trimmed = static_cast<std::size_t>(checkpoint.integer("run.trimmed"));
  }
  // Restart file: every particle frame (and the last) rewrites checkpoint.bin atomically.
  const std::string checkpoint_path = (out / "checkpoint.bin").string();
  auto save_checkpoint = [&]() {
    Kokkos::Timer t;
    io::Checkpoint c;
    system.save_state(c);
    if (coupled) coupled->save_state(c);
    probes.save(c);
    if (cg) cg->save(c);
    if (shear) shear->save(c);
    if (triaxial) triaxial->save(c);
    c.set_int("run.frames", frames);
    c.set_int("run.field_frames", field_frames);
    c.set_int("run.prep_phase", prep_phase);
    c.set_int("run.trimmed", static_cast<std::int64_t>(trimmed));
    c.reals["run.observers"] = {still_since, still_front, still_height, t_trim};
    io::write_checkpoint(checkpoint_path, c);
    output_s += t.seconds();
  };
  const std::int64_t first_step = system.steps();  // > 0 after a restart
  Kokkos::Timer run_timer;
  for (std::int64_t s = system.steps() + 1; s <= total_steps; ++s) {
    // The last fluid step is not cut at t_end: the fluid may end up to one step ahead of the
    // grains, and a run continued from its checkpoint goes on exactly as one never stopped.
    if (shear) shear->before_step(system);
    if (triaxial) triaxial->before_step(system);
    if (coupled)
      coupled->step();
    else
      system.step();
    const bool log_now = s % log_every == 0 || s == total_steps;
    if (cg_every > 0 && s % cg_every == 0 && s != total_steps) record_cg();
    if (log_now) {
      last = log_row();
      if (shear) shear->sample(system);
      if (triaxial) {
        triaxial->log(system);
        if (triaxial->finished()) stopped_by = "triaxial_done";
      }
      // A blown-up run stops at once, keeping its last good frame, and says what went bad where.
      const double fluid_ke = fluid ? fluid->kinetic_energy() : 0.0;
      const char* bad = !std::isfinite(last.kinetic())  ? "grain kinetic energy"
                        : !std::isfinite(last.max_speed) ? "largest grain speed"
                        : !std::isfinite(last.potential_elastic) ? "elastic energy"
                        : !std::isfinite(fluid_ke)       ? "fluid kinetic energy"
                                                         : nullptr;
      if (bad) {
        char msg[256];
        std::snprintf(msg, sizeof msg, "the %s became non-finite at step %lld (t = %.6g s)", bad,
                      static_cast<long long>(system.steps()), system.time());
        failure = msg;
        stopped_by = "non_finite";
        break;
      }
      if (ts.stop_kinetic_energy > 0 && system.time() >= ts.stop_check_after &&
          last.kinetic() < ts.stop_kinetic_energy) {
        stopped_by = "kinetic_energy";
      }
      if (ro.enabled && ro.stop_when_still > 0 && system.time() >= ro.still_after) {
        const bool moved = std::fabs(deposit.front - still_front) > ro.still_front_tolerance ||
                           std::fabs(deposit.height - still_height) > 0.01 * ro.column_height;
        if (still_since < 0 || moved) {
          still_since = system.time();
          still_front = deposit.front;
          still_height = deposit.height;
        } else if (system.time() - still_since >= ro.stop_when_still) {
          stopped_by = "deposit_at_rest";
        }
      }
      if (prep.enabled && last.kinetic() < prep.rest_kinetic_energy) {
        if (prep_phase == 0 && system.time() >= prep.rest_check_after) {
          trimmed = system.remove_above(prep.axis, prep.trim_height);
          t_trim = system.time();
          prep_phase = 1;
          if (!options.quiet)
            std::fprintf(stderr, "[shoal] preparation: at rest at t = %.4g s, trimmed %zu grains above %.4g m\n",
                         t_trim, trimmed, prep.trim_height);
        } else if (prep_phase == 1 && system.time() >= t_trim + prep.rest_check_after) {
          stopped_by = "prepared";
        }
      }
      // What a run that may end before t_end (so before its ETA) is waiting for.
      {
        char note[256] = "";
        if (prep.enabled) {
          std::snprintf(note, sizeof note, "[%s: KE %.2g J, at rest below %.2g J]",
                        prep_phase == 0 ? "pour and settle" : "trimmed, settling again", last.kinetic(),
                        prep.rest_kinetic_energy);
        } else {
          // Either stop rule may end the run: say where each stands.
          int used = 0;
          if (ts.stop_kinetic_energy > 0)
            used = std::snprintf(note, sizeof note, "[KE %.2g J, stops below %.2g J after t = %.3g s]",
                                 last.kinetic(), ts.stop_kinetic_energy, ts.stop_check_after);
          if (ro.enabled && ro.stop_when_still > 0 && used >= 0 && static_cast<std::size_t>(used) < sizeof note) {
            const bool watching = still_since >= 0 && system.time() >= ro.still_after;
            if (watching)
              std::snprintf(note + used, sizeof note - used, "%s[front %.4g m, still for %.3g of %.3g s]",
                            used > 0 ? " " : "", deposit.front, system.time() - still_since, ro.stop_when_still);
            else
              std::snprintf(note + used, sizeof note - used, "%s[front %.4g m, stops when still after t = %.3g s]",
                            used > 0 ? " " : "", deposit.front, ro.still_after);
          }
        }
        progress.note(note);
      }
    }
    if (scene.output.particles && frame_every > 0 && s % frame_every == 0 && s != total_steps) {
      write_frame();
      save_checkpoint();
    }
    progress.update(system.time(), system.steps());
    if (stop.requested()) stopped_by = "interrupted";
    if (stopped_by != "t_end") break;
  }
  const double run_s = run_timer.seconds();
  stop.release();
  if (failure.empty()) {
    if (!(system.steps() % log_every == 0 || system.steps() == total_steps)) last = log_row();
    if (scene.output.particles) write_frame();
    if (cg) record_cg();
    save_checkpoint();
  }
  progress.finish(system.time(), system.steps(), stopped_by);

  nlohmann::json j = summary_head(scene, setup_s, run_s, output_s);
  const double stepping_s = j["stepping_time_s"].get<double>();
  j["n_particles"] = system.size();
  if (seeded_springs > 0) j["packing_contact_springs_loaded"] = seeded_springs;
  j["steps"] = system.steps();
  j["dt_s"] = dt;
  j["contact_time_s"] = ts.contact_time;
  j["simulated_time_s"] = system.time();
  // Over the steps this process made (a restarted run's earlier steps are not in stepping_s).
  j["particle_steps_per_second"] =
      static_cast<double>(system.size()) * static_cast<double>(system.steps() - first_step) / stepping_s;
  j["time_split_s"] = {{"neighbor", system.phase_times().neighbor},
                       {"contact", system.phase_times().contact},
                       {"integrate", system.phase_times().integrate}};
  j["bytes_per_particle"] = system.bytes_per_particle();
  j["neighbor_rebuilds"] = system.rebuilds();
  j["particle_reorders"] = system.reorders();
  j["force_list"] = system.half_list() ? "half" : "full";
  j["stopped_by"] = stopped_by;
  j["checkpoint"] = failure.empty() ? "checkpoint.bin" : "checkpoint.bin (the last good one)";
  if (restart) {
    j["restarted_from"] = options.restart;
    j["steps_this_run"] = system.steps() - first_step;
  }
  if (!failure.empty()) {
    char name[64];
    std::snprintf(name, sizeof name, "particles_%06d.h5", frames - 1);
    j["error"] = failure;
    j["last_good_frame"] = frames > 0 ? name : "";
  }
  j["frames"] = frames;
  j["final"] = diagnostics_json(last, walls);
  if (fluid) {
    j["fluid_cells"] = fluid->grid().cells();
    const auto& cs = coupled->stats();
    const double per_step = cs.fluid_steps > 0 ? 1.0 / double(cs.fluid_steps) : 0.0;
    j["fluid_steps"] = cs.fluid_steps;
    j["fluid_steps_limited_by_particle_cfl"] = cs.particle_limited_steps;
    j["fluid_steps_limited_by_relaxation"] = cs.relaxation_limited_steps;
    j["dem_substeps_per_fluid_step"] = double(cs.dem_substeps) * per_step;
    j["pressure_iterations_per_fluid_step"] = double(cs.pressure_iterations) * per_step;
    j["continuity_residual_max_per_s"] = cs.max_continuity;
    j["fluid_time_s"] = cs.fluid_s;
    j["coupling_time_s"] = cs.coupling_s;
    j["dem_time_s"] = std::max(0.0, stepping_s - cs.fluid_s - cs.coupling_s);
    j["fluid_and_coupling_share"] = (cs.fluid_s + cs.coupling_s) / stepping_s;
    j["cells_clamped_at_min_fluid_fraction"] = coupled->coupler().clamped_cells();
    j["fluid_kinetic_energy_J"] = fluid->kinetic_energy();
    if (!probes.empty()) j["probes"] = probes.summary();
    if (scene.permeability.enabled) j["permeability"] = permeability_json(scene, *coupled, system.to_host());
    if (!scene.particles.fixed) {
      const auto& lub = coupled->lubrication();
      j["lubrication"] = {
          {"max_log10_X", lub.max_log10_x},
          {"p95_log10_X", lub.percentile_log10_x(0.95)},
          {"max_log10_Y", lub.max_log10_y},
          {"significant_fraction", lub.samples > 0 ? lub.significant / lub.samples : 0.0},
          {"samples", lub.samples},
          {"terminal_velocity_m_per_s", lub.terminal_velocity},
          {"definition",
           "Carrara et al. (2019): X = A v_rel/U_T, Y = v_f/(2 alpha U_T), significant where log10 X > 0, "
           "log10 Y > 0 and log10 X/log10 Y > 1; A = 1 (grain diameters), v_rel = |u_f - v_p|, v_f = |u_f|, "
           "alpha = eps^4.14, every grain at every log row"}};
    }
  }
  if (cg) j["coarse_grain"] = cg->summary();
  if (shear) {
    const nlohmann::json sc = shear->summary();
    j["shear_cell"] = sc;
    for (const char* key : {"inertial_number", "viscous_number", "friction_mu", "packing_fraction"})
      if (sc.contains(key)) j[key] = sc[key];
  }
  if (triaxial) {
    const nlohmann::json tj = triaxial->summary();
    j["triaxial"] = tj;
    for (const char* key : {"compressibility_E_per_Pa", "dilation_strength_beta"})
      if (tj.contains(key)) j[key] = tj[key];
  }
  if (j.contains("permeability")) {
    const nlohmann::json pj = j["permeability"];
    j["permeability_m2"] = pj["permeability_m2"];
    j["porosity"] = pj["porosity"];
  }
  if (ro.enabled) {
    const double front = deposit.front;
    j["front_position_final_m"] = front;
    j["runout_Lf_over_Li"] = (front - ro.origin) / ro.column_length;
    j["height_Hf_over_Hi"] = deposit.height / ro.column_height;
    j["t_stop_s"] = system.time();
    j["runout"] = {{"bin_m", ro.bin}, {"packing", ro.packing}, {"threshold_m", ro.threshold}, {"median_bins", ro.median_bins},
                   {"still_front_tolerance_m", ro.still_front_tolerance},
                   {"origin_m", ro.origin}, {"column_length_m", ro.column_length},
                   {"column_height_m", ro.column_height},
                   {"definition", "front: far edge of the contiguous run of bins, from the thickest downstream, whose median-filtered deposit thickness is at least threshold"}};
  }
  if (prep.enabled) {
    j["preparation"] = preparation_json(system.to_host(), scene, prep_phase, t_trim, trimmed, frames);
    // A stable name for collapse scenes to load (the frame numbers vary with the run).
    if (prep_phase == 1 && frames > 0) {
      const std::string last = j["preparation"]["packing_file"].get<std::string>();
      // The last frame and the grain-grain springs of the settled packing (a collapse loads
      // both: its contacts start where the preparation left them).
      io::ParticleFrame packing = io::read_particle_frame((out / last).string());
      packing.contacts = system.contact_springs();
      io::write_particle_frame((out / "packing.h5").string(), packing);
      j["preparation"]["packing_file"] = "packing.h5";
      j["preparation"]["contact_springs"] = packing.contacts.size();
    }
  }
  io::write_text_file_atomic((out / "summary.json").string(), j.dump(2) + "\n");
  return j;
}

}  // namespace shoal::sim
