#include "sim/simulation.hpp"

#include <Kokkos_Timer.hpp>
#include <cmath>
#include <cstdio>
#include <limits>

#include "core/progress.hpp"
#include "dem/packing.hpp"
#include "io/atomic_file.hpp"
#include "kernels/drag/drag_laws.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "sim/cg_output.hpp"
#include "sim/outputs.hpp"
#include "sim/preparation.hpp"
#include "sim/probes.hpp"
#include "sim/runout.hpp"
#include "sim/shear_cell.hpp"
#include "sim/stop_rules.hpp"
#include "sim/triaxial.hpp"

namespace shoal::sim {

namespace {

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

/// Darcy permeability of a fixed bed: k = mu_f U dx / (p'_lower - p'_upper), U the inflow's
/// superficial velocity, beside Kozeny-Carman and the drag law's own prediction.
template <class ExecSpace>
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

template <class ExecSpace>
Simulation<ExecSpace>::Simulation(const core::Scene& scene, const RunOptions& options)
    : scene_(scene), options_(options), out_(options.out_dir), restarted_(!options.restart.empty()) {
  Kokkos::Timer setup_timer;
  const bool root = parallel::world().root();
  if (restarted_) checkpoint_ = io::read_checkpoint(options_.restart);
  // A packing file's grain-grain springs come with its grains (untiled packings only).
  io::ContactTable springs;
  const dem::HostParticles initial = restarted_ ? dem::DemSystem<ExecSpace>::checkpoint_particles(checkpoint_)
                                                : dem::make_initial_particles(scene_, &springs);
  dem_ = std::make_unique<dem::DemSystem<ExecSpace>>(scene_, initial);
  if (springs.size() > 0) seeded_springs_ = dem_->seed_contact_springs(springs);
  springs = io::ContactTable{};  // seeded: the host copy is not needed for the rest of the run
  // CFD-DEM: the fluid steps first, the grains follow in DEM substeps with its fields frozen.
  if (scene_.coupling.enabled) coupled_ = std::make_unique<coupling::CoupledSystem<ExecSpace>>(scene_, *dem_);
  if (restarted_) {
    if (checkpoint_.has("fluid.time") != bool(coupled_))
      throw std::runtime_error("shoal: the checkpoint " + options_.restart + " was not written by this kind of scene");
    dem_->restore_state(checkpoint_);
    if (coupled_) coupled_->restore_state(checkpoint_);
    // The tables go on from the checkpoint's time: rows logged after it (a run killed without
    // its exit checkpoint restarts from the last frame's) are dropped, not logged twice.
    const double t_ckpt = dem_->time() + 0.5 * scene_.time.dt;
    for (const char* table : {"timeseries.csv", "probes.csv", "cg_probes.csv", "triaxial.csv"}) {
      if (!root) break;
      const std::size_t dropped = io::trim_csv_rows_after((out_ / table).string(), t_ckpt);
      if (dropped > 0 && !options_.quiet)
        std::fprintf(stderr, "[shoal] restart: %zu rows of %s after t = %.6g s dropped (logged after the checkpoint)\n",
                     dropped, table, dem_->time());
    }
  }
  const auto& ts = scene_.time;
  total_steps_ = static_cast<std::int64_t>(std::ceil(ts.t_end / ts.dt - 1e-9));
  log_every_ = steps_per(scene_.output.log_interval);
  frame_every_ = scene_.output.interval > 0 ? steps_per(scene_.output.interval) : 0;
  build_observers();
  if (restarted_) {
    for (auto& o : observers_) o->restore(checkpoint_, *this);
    checkpoint_ = io::Checkpoint{};
  }
  setup_s_ = setup_timer.seconds();

  if (root) {
    timeseries_.open(out_ / "timeseries.csv", restarted_ ? std::ios::app : std::ios::trunc);
    if (!timeseries_) throw std::runtime_error("shoal::io: cannot write " + (out_ / "timeseries.csv").string());
    if (!restarted_) timeseries_ << timeseries_header();
  }
}

template <class ExecSpace>
Simulation<ExecSpace>::~Simulation() = default;

// The list's order is part of the results. Within each hook the observers run in this order:
// the shear cell's drive before the triaxial servo (before_step); the fluid probes' row before
// the runout's deposit (sample); the shear cell's and the triaxial's measurements before the
// non-finite guard (a bad row is still logged to triaxial.csv), the guard before every stop
// rule, and the stop rules in the order of their precedence: the last to call stop() on a row
// names the reason (triaxial_done, kinetic_energy, deposit_at_rest, prepared); the
// preparation's trim after every measurement of its row (after_log); frames, then the
// coarse-grained fields, then the checkpoint that counts both (start, end_step, finish).
template <class ExecSpace>
void Simulation<ExecSpace>::build_observers() {
  const auto& sc = scene_;
  auto& dem = *dem_;
  if (coupled_ && !sc.probes.empty()) {
    // Fluid probes (a dry scene's [[probe]]s serve the coarse-graining only). The early window
    // opens with the first gate (or at t = 0), the late one is the run's second half.
    double first_gate = std::numeric_limits<double>::infinity();
    for (const auto& w : sc.walls) first_gate = std::min(first_gate, w.open_time);
    observers_.push_back(std::make_unique<ProbeLog<ExecSpace>>(sc.probes, (out_ / "probes.csv").string(),
                                                               std::isfinite(first_gate) ? first_gate : 0.0, 0.1,
                                                               0.5 * sc.time.t_end, restarted_));
  }
  if (sc.shear_cell.enabled) observers_.push_back(std::make_unique<ShearCell<ExecSpace>>(sc, dem, restarted_));
  if (sc.triaxial.enabled)
    observers_.push_back(
        std::make_unique<Triaxial<ExecSpace>>(sc, dem, (out_ / "triaxial.csv").string(), restarted_));
  observers_.push_back(std::make_unique<NonFiniteGuard<ExecSpace>>());
  if (sc.time.stop_kinetic_energy > 0) observers_.push_back(std::make_unique<KineticEnergyStop<ExecSpace>>());
  if (sc.runout.enabled) observers_.push_back(std::make_unique<RunoutTracker<ExecSpace>>(sc.runout));
  if (sc.preparation.enabled) observers_.push_back(std::make_unique<Preparation<ExecSpace>>(sc.preparation));
  auto frames = std::make_unique<FrameWriter<ExecSpace>>(*this);
  frames_ = frames.get();
  observers_.push_back(std::move(frames));
  if (sc.coarse_grain.enabled)
    observers_.push_back(std::make_unique<CgOutput<ExecSpace>>(sc, out_.string(), restarted_));
  observers_.push_back(std::make_unique<Checkpointer<ExecSpace>>(*this));
}

template <class ExecSpace>
std::int64_t Simulation<ExecSpace>::steps_per(double interval) const {
  return std::max<std::int64_t>(1, std::llround(interval / scene_.time.dt));
}

template <class ExecSpace>
bool Simulation<ExecSpace>::frame_step() const {
  const std::int64_t s = dem_->steps();
  return scene_.output.particles && frame_every_ > 0 && s % frame_every_ == 0 && s != total_steps_;
}

template <class ExecSpace>
int Simulation<ExecSpace>::particle_frames() const {
  return frames_->frames();
}

template <class ExecSpace>
void Simulation<ExecSpace>::fail(const std::string& message) {
  failure_ = message;
  stopped_by_ = "non_finite";
}

template <class ExecSpace>
void Simulation<ExecSpace>::save(io::Checkpoint& c) {
  checkpoint_fixed_keys(c);
  dem_->save_state(c);
  if (coupled_) coupled_->save_state(c);
  for (const auto& o : observers_) o->save(c);
}

template <class ExecSpace>
std::string Simulation<ExecSpace>::timeseries_header() const {
  std::string s =
      "time_s,step,kinetic_translational_J,kinetic_rotational_J,potential_gravity_J,"
      "potential_elastic_J,total_energy_J,coordination,contacts,max_overlap_ratio,max_speed_m_per_s,"
      "neighbor_rebuilds";
  for (const auto& w : dem_->wall_names()) s += ",wall_" + w + "_fx_N,wall_" + w + "_fy_N,wall_" + w + "_fz_N";
  for (const auto& o : observers_) o->columns(s);
  if (coupled_)
    s += ",drag_mean_N,drag_max_N,pressure_force_mean_N,pressure_force_max_N,contact_force_mean_N,"
         "contact_force_max_N,fluid_kinetic_energy_J";
  if (dem_->distributed()) s += ",imbalance_max_over_mean";
  return s + "\n";
}

template <class ExecSpace>
void Simulation<ExecSpace>::log_row(LogRow& row) {
  Kokkos::Timer t;
  auto& system = *dem_;
  row.diagnostics = system.diagnostics();
  const dem::Diagnostics& d = row.diagnostics;
  row.text << system.time() << ',' << system.steps() << ',' << d.kinetic_translational << ','
           << d.kinetic_rotational << ',' << d.potential_gravity << ',' << d.potential_elastic << ','
           << d.total_energy() << ',' << d.coordination << ',' << d.contacts << ',' << d.max_overlap_ratio << ','
           << d.max_speed << ',' << system.rebuilds();
  for (const auto& f : d.wall_force) row.text << ',' << f[0] << ',' << f[1] << ',' << f[2];
  for (auto& o : observers_) o->sample(*this, row);
  // The fluid's columns close the row.
  if (coupled_) {
    if (!scene_.particles.fixed) coupled_->sample_lubrication();
    const dem::HydroDiagnostics hd = system.hydro_diagnostics();
    row.text << ',' << hd.drag_mean << ',' << hd.drag_max << ',' << hd.pressure_mean << ',' << hd.pressure_max
             << ',' << hd.contact_mean << ',' << hd.contact_max << ',' << fluid()->kinetic_energy();
  }
  if (system.distributed()) row.text << ',' << system.current_imbalance();
  row.text << '\n';
  if (timeseries_.is_open()) {
    timeseries_ << row.text.str();
    timeseries_.flush();
  }
  output_s_ += t.seconds();
  last_ = row.diagnostics;
}

template <class ExecSpace>
std::string Simulation<ExecSpace>::progress_note() const {
  std::string note;
  for (const auto& o : observers_) {
    const std::string n = o->progress_note(*this);
    if (n.empty()) continue;
    if (!note.empty()) note += ' ';
    note += n;
  }
  return note.substr(0, 255);
}

template <class ExecSpace>
nlohmann::json Simulation<ExecSpace>::run() {
  for (auto& o : observers_) o->start(*this);
  if (restarted_) {
    last_ = dem_->diagnostics();
  } else {
    LogRow row;
    log_row(row);
  }

  const bool root = parallel::world().root();
  StopSignals stop;
  core::Progress progress(options_.quiet || !root ? "never" : scene_.output.progress, scene_.time.t_end);
  auto& system = *dem_;
  first_step_ = system.steps();  // > 0 after a restart
  const double output_before_loop = output_s_;
  Kokkos::Timer run_timer;
  for (std::int64_t s = system.steps() + 1; s <= total_steps_; ++s) {
    // The last fluid step is not cut at t_end: the fluid may end up to one step ahead of the
    // grains, and a run continued from its checkpoint goes on exactly as one never stopped.
    for (auto& o : observers_) o->before_step(*this);
    if (coupled_)
      coupled_->step();
    else
      system.step();
    for (auto& o : observers_) o->after_step(*this);
    if (s % log_every_ == 0 || s == total_steps_) {
      LogRow row;
      log_row(row);
      for (auto& o : observers_) {
        o->after_log(*this, row);
        if (failed()) break;
      }
      if (failed()) break;
      progress.note(progress_note());
    }
    for (auto& o : observers_) o->end_step(*this);
    progress.update(system.time(), system.steps());
    if (parallel::world().any(stop.requested())) stopped_by_ = "interrupted";
    if (stopped_by_ != "t_end") break;
  }
  const double run_s = run_timer.seconds();
  loop_output_s_ = output_s_ - output_before_loop;
  stop.release();
  if (!failed()) {
    if (!(system.steps() % log_every_ == 0 || system.steps() == total_steps_)) {
      LogRow row;
      log_row(row);
    }
    for (auto& o : observers_) o->finish(*this);
  }
  progress.finish(system.time(), system.steps(), stopped_by_);

  const nlohmann::json j = summary(setup_s_, run_s);
  if (root) io::write_text_file_atomic((out_ / "summary.json").string(), j.dump(2) + "\n");
  return j;
}

template <class ExecSpace>
nlohmann::json Simulation<ExecSpace>::summary(double setup_s, double run_s) {
  auto& system = *dem_;
  const auto& ts = scene_.time;
  nlohmann::json j = summary_head(scene_, setup_s, run_s, loop_output_s_, output_s_);
  const double stepping_s = j["stepping_time_s"].get<double>();
  const std::size_t grains = system.global_size();
  j["n_particles"] = grains;
  if (seeded_springs_ > 0) j["packing_contact_springs_loaded"] = seeded_springs_;
  j["steps"] = system.steps();
  j["dt_s"] = ts.dt;
  j["contact_time_s"] = ts.contact_time;
  j["simulated_time_s"] = system.time();
  // Over the steps this process made (a restarted run's earlier steps are not in stepping_s).
  j["particle_steps_per_second"] =
      static_cast<double>(grains) * static_cast<double>(system.steps() - first_step_) / stepping_s;
  j["time_split_s"] = {{"neighbor", system.phase_times().neighbor},
                       {"contact", system.phase_times().contact},
                       {"integrate", system.phase_times().integrate}};
  j["bytes_per_particle"] = system.bytes_per_particle();
  j["neighbor_rebuilds"] = system.rebuilds();
  j["neighbor_entries"] = system.list_entries();
  j["walls"] = system.wall_names().size();
  j["particle_reorders"] = system.reorders();
  j["force_list"] = system.half_list() ? "half" : "full";
  {
    const auto& world = parallel::world();
    nlohmann::json par;
    par["processes"] = world.size();
    if (system.distributed()) {
      const auto& g = system.rank_grid();
      par["ranks"] = {g.dims[0], g.dims[1], g.dims[2]};
      par["imbalance_max_over_mean"] = system.imbalance();
      par["rebalances"] = system.rebalances();
      par["boundary_pairs"] = system.boundary_pairs_once() ? "once" : "both";
      par["cuts_m"] = {system.cuts()[0], system.cuts()[1], system.cuts()[2]};
      par["ghosts_max"] = world.max(double(system.ghosts()));
      par["communicate_s"] = world.max(system.phase_times().communicate);
      par["redistribute_s"] = world.max(system.phase_times().redistribute);
      const double steps = std::max<double>(1.0, double(system.steps() - first_step_));
      if (coupled_) par["cell_sums_s"] = world.max(coupled_->coupler().cell_sums_time());
      par["bytes_sent_per_step_max"] = world.max(system.bytes_sent()) / steps;
      par["messages_sent_per_step_max"] = world.max(double(system.messages_sent())) / steps;
    }
    j["parallel"] = par;
  }
  j["stopped_by"] = stopped_by_;
  if (restarted_) {
    j["restarted_from"] = options_.restart;
    j["steps_this_run"] = system.steps() - first_step_;
  }
  j["final"] = diagnostics_json(last_, system.wall_names());
  if (coupled_) {
    auto* fluid = this->fluid();
    j["fluid_cells"] = fluid->grid().cells();
    const auto& cs = coupled_->stats();
    const double per_step = cs.fluid_steps > 0 ? 1.0 / double(cs.fluid_steps) : 0.0;
    j["fluid_steps"] = cs.fluid_steps;
    j["fluid_steps_limited_by_particle_cfl"] = cs.particle_limited_steps;
    j["fluid_steps_limited_by_relaxation"] = cs.relaxation_limited_steps;
    j["dem_substeps_per_fluid_step"] = double(cs.dem_substeps) * per_step;
    j["pressure_iterations_per_fluid_step"] = double(cs.pressure_iterations) * per_step;
    j["pressure_solver"] = scene_.fluid.pressure_solver;
    j["continuity_residual_max_per_s"] = cs.max_continuity;
    j["fluid_time_s"] = cs.fluid_s;
    j["coupling_time_s"] = cs.coupling_s;
    j["dem_time_s"] = std::max(0.0, stepping_s - cs.fluid_s - cs.coupling_s);
    j["fluid_and_coupling_share"] = (cs.fluid_s + cs.coupling_s) / stepping_s;
    j["cells_clamped_at_min_fluid_fraction"] = coupled_->coupler().clamped_cells();
    j["fluid_kinetic_energy_J"] = fluid->kinetic_energy();
    if (scene_.permeability.enabled) {
      const nlohmann::json pj = permeability_json(scene_, *coupled_, system.to_host());
      j["permeability"] = pj;
      j["permeability_m2"] = pj["permeability_m2"];
      j["porosity"] = pj["porosity"];
    }
    if (!scene_.particles.fixed) {
      const auto& lub = coupled_->lubrication();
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
  for (auto& o : observers_) o->summary(j, *this);
  return j;
}

#define SHOAL_INSTANTIATE_SIMULATION(SPACE) template class Simulation<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_SIMULATION)

}  // namespace shoal::sim
