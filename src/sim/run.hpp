// `shoal run`: prepares the output folder (scene.resolved.toml; a fresh run clears the files
// of an earlier one) and runs the scene to its end: particle scenes through sim::Simulation
// (simulation.hpp: the systems, the observers and the loop), fluid-only scenes through
// run_fluid_scene. Together they write the results contract (summary.json, timeseries.csv,
// frames, checkpoint.bin).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "cfd/fluid_solver.hpp"
#include "core/scene.hpp"
#include "coupling/coupled_system.hpp"

namespace shoal::sim {

struct RunOptions {
  std::string out_dir = "results";
  bool quiet = false;
  std::string restart;  // checkpoint to continue from (empty: start at t = 0)
};

/// Runs the scene on Kokkos' default execution space; returns summary.json's content.
/// A restart (options.restart) continues the run of that checkpoint in out_dir.
nlohmann::json run_scene(const core::Scene& scene, const RunOptions& options);

/// SIGINT/SIGTERM stop a run cleanly: installed for the lifetime of the object,
/// the previous handlers restored on release(); requested() once a signal came.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals() { release(); }
  void release();
  bool requested() const;

 private:
  void (*previous_int_)(int) = nullptr;
  void (*previous_term_)(int) = nullptr;
  bool installed_ = false;
};

/// The keys every summary.json starts with: runtime_info(), the scene, the backend and
/// the wall-time split (stepping = run minus output).
/// The summary's first keys. loop_s: the time loop's wall time; loop_output_s: the output
/// written inside it; output_s: all output (before, inside and after the loop).
nlohmann::json summary_head(const core::Scene& scene, double setup_s, double loop_s, double loop_output_s,
                            double output_s);

using coupling::coupling_settings;
using coupling::fluid_grid;
using coupling::fluid_settings;

/// The fluid-only path of run_scene ([fluid] without [particles]); out_dir exists and holds
/// scene.resolved.toml already.
nlohmann::json run_fluid_scene(const core::Scene& scene, const RunOptions& options);

/// Estimates printed by `shoal check`: particle count, memory, derived steps.
nlohmann::json describe_scene(const core::Scene& scene);

/// Version, Kokkos version, backends, threads, device.
nlohmann::json runtime_info();

}  // namespace shoal::sim
