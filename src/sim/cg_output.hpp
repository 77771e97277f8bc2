// Coarse-grained fields of a run ([coarse_grain] in the scene): cg_NNNNNN.h5 + cg.xmf at
// the coarse-graining interval, and at every [[probe]] point one row per frame in
// cg_probes.csv (friction, normalised pore pressure, strain rates, accumulated strains, ...).
#pragma once

#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "analysis/coarse_grain.hpp"
#include "core/scene.hpp"
#include "coupling/coupled_system.hpp"
#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"
#include "io/xdmf.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

/// Settings of the coarse-grainer for a scene (domain, bins, grain density, fluid viscosity).
analysis::CgSettings cg_settings(const core::Scene& scene);

/// cg_probes.csv, shared by runs and `shoal analyze`: the header for these probes, and one row
/// (the fields of each probe's bin and its accumulated strains).
std::string cg_probe_header(const std::vector<core::ProbeSpec>& probes);
template <class Grainer>
std::string cg_probe_row(double time, const Grainer& cg, const std::vector<int>& bins,
                         const analysis::StrainTracker& strain);

template <class ExecSpace>
class CgOutput final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  /// append: a restarted run continues cg_probes.csv and the cg.xmf series.
  CgOutput(const core::Scene& scene, const std::string& out_dir, bool append);
  /// Coarse-grains the present state and writes the next cg_*.h5 frame and probe row.
  void record(dem::DemSystem<ExecSpace>& dem, const coupling::CoupledSystem<ExecSpace>* coupled);
  int frames() const { return frames_; }
  nlohmann::json summary() const;
  /// A frame at t = 0, at every coarse_grain.interval (steps before the last) and at the end.
  void start(Sim& sim) override;
  void after_step(Sim& sim) override;
  void finish(Sim& sim) override;
  /// "cg." keys.
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "coarse_grain".
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  core::Scene scene_;
  std::string out_dir_;
  analysis::CoarseGrainer<ExecSpace> grainer_;
  io::XdmfGridSeries xdmf_;
  std::ofstream csv_;  // root only
  std::vector<int> probe_bins_;
  analysis::StrainTracker strain_;
  int frames_ = 0;
  std::int64_t every_ = 0;  // steps between frames (0: none but the first and the last)

  void record(Sim& sim);
};

}  // namespace shoal::sim
