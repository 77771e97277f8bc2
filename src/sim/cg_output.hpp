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
class CgOutput {
 public:
  /// append: a restarted run continues cg_probes.csv and the cg.xmf series.
  CgOutput(const core::Scene& scene, const std::string& out_dir, bool append);
  /// Coarse-grains the present state and writes the next cg_*.h5 frame and probe row.
  void record(dem::DemSystem<ExecSpace>& dem, const coupling::CoupledSystem<ExecSpace>* coupled);
  int frames() const { return frames_; }
  nlohmann::json summary() const;
  void save(io::Checkpoint& c) const;
  void restore(const io::Checkpoint& c);

 private:
  core::Scene scene_;
  std::string out_dir_;
  analysis::CoarseGrainer<ExecSpace> grainer_;
  io::XdmfGridSeries xdmf_;
  std::ofstream csv_;
  std::vector<int> probe_bins_;
  analysis::StrainTracker strain_;
  int frames_ = 0;
};

}  // namespace shoal::sim
