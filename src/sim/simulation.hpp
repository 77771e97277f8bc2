// The driver of a particle run (DEM or CFD-DEM): owns the systems and the observers, and
// steps them from t = 0 (or a checkpoint) to t_end or a stop rule. What it writes itself:
// timeseries.csv (the DEM diagnostics, the observers' columns, the fluid's) and summary.json
// (the systems' keys and every observer's section). Every decision of the loop reads global
// values (the same on every process); files are written by parallel::world().root() only.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cfd/fluid_solver.hpp"
#include "core/scene.hpp"
#include "coupling/coupled_system.hpp"
#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"
#include "sim/observer.hpp"
#include "sim/run.hpp"

namespace shoal::sim {

template <class ExecSpace>
class FrameWriter;

template <class ExecSpace>
class Simulation {
 public:
  /// Builds the systems and the observers of `scene`; options.out_dir exists. A restart reads
  /// options.restart and restores the systems and every observer from it.
  Simulation(const core::Scene& scene, const RunOptions& options);
  ~Simulation();
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  /// Steps to the end, writes summary.json and returns its content.
  nlohmann::json run();

  // What observers read.
  const core::Scene& scene() const { return scene_; }
  const std::filesystem::path& out() const { return out_; }
  bool restarted() const { return restarted_; }
  bool quiet() const { return options_.quiet; }
  dem::DemSystem<ExecSpace>& dem() { return *dem_; }
  const dem::DemSystem<ExecSpace>& dem() const { return *dem_; }
  coupling::CoupledSystem<ExecSpace>* coupled() { return coupled_.get(); }
  /// The fluid of a CFD-DEM run (nullptr for a dry one).
  cfd::FluidSolver<ExecSpace>* fluid() { return coupled_ ? &coupled_->fluid() : nullptr; }
  std::int64_t total_steps() const { return total_steps_; }
  /// Steps between outputs `interval` seconds apart (at least 1).
  std::int64_t steps_per(double interval) const;
  /// Whether the step just made writes a particle frame (and the checkpoint beside it).
  bool frame_step() const;
  /// Particle frames written so far (a restart counts the earlier run's).
  int particle_frames() const;
  /// Ends the run after this step; the last call of a log row names the reason in summary.json.
  void stop(const std::string& reason) { stopped_by_ = reason; }
  /// Ends the run at once on bad numbers: no later after_log, no final outputs (the last good
  /// frame and checkpoint stay); `message` becomes summary.json's "error".
  void fail(const std::string& message);
  bool failed() const { return !failure_.empty(); }
  const std::string& failure() const { return failure_; }
  /// Wall time spent writing output, for summary.json's time split.
  void add_output_time(double seconds) { output_s_ += seconds; }
  /// The whole restart state: the systems' and every observer's keys.
  void save(io::Checkpoint& c);

 private:
  void build_observers();
  /// Makes and writes the next timeseries.csv row: the DEM diagnostics, the observers' samples
  /// and columns, the fluid's columns.
  void log_row(LogRow& row);
  std::string timeseries_header() const;
  std::string progress_note() const;
  nlohmann::json summary(double setup_s, double run_s);

  const core::Scene& scene_;
  RunOptions options_;
  std::filesystem::path out_;
  bool restarted_ = false;
  io::Checkpoint checkpoint_;  // the one restarted from (emptied once restored)
  std::size_t seeded_springs_ = 0;
  std::unique_ptr<dem::DemSystem<ExecSpace>> dem_;
  std::unique_ptr<coupling::CoupledSystem<ExecSpace>> coupled_;
  std::vector<std::unique_ptr<Observer<ExecSpace>>> observers_;
  FrameWriter<ExecSpace>* frames_ = nullptr;  // one of observers_
  std::ofstream timeseries_;                  // root only
  std::int64_t total_steps_ = 0, log_every_ = 1, frame_every_ = 0;
  std::int64_t first_step_ = 0;  // > 0 after a restart
  std::string stopped_by_ = "t_end";
  std::string failure_;
  double setup_s_ = 0, output_s_ = 0;
  double loop_output_s_ = 0;  // the part of output_s_ written inside the time loop
  dem::Diagnostics last_;  // of the last log row (a restart: of its checkpoint)
};

}  // namespace shoal::sim
