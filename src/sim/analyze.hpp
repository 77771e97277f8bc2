// `shoal analyze OUTPUT_DIR`: coarse-grains every saved particle frame of a run (their
// contact stress moments included) into OUTPUT_DIR/analysis/: cg_*.h5 + cg.xmf, cg_probes.csv
// at the scene's probes, rheology_samples.csv (the flowing bins of every frame: I, I_v, K,
// mu, phi, ...) and rheology_fit.json (mu(I) for a dry run, mu(I_v) and mu(K) for a wet one).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

namespace shoal::sim {

struct AnalyzeOptions {
  std::string out_dir;         // default OUTPUT_DIR/analysis
  std::string bin;             // cubic bin size ("4 d" or metres); default the scene's [coarse_grain] or 4 d
  double flowing_fraction = 0.1;  // rheology samples: bins whose deviatoric rate is at least this x the frame's largest
  double min_packing = 0.45;      // ... and dense: at least this packing fraction, I <= max_inertial
  double max_inertial = 1.0;
  double alpha = 1.232;
  /// --breaching: compare the excess pore pressure ahead of the retreating column face with
  /// You et al.'s solution (analysis/breaching.hpp). E, beta from a triaxial run's summary.json,
  /// k from a permeability run's (or the numbers given).
  bool breaching = false;
  std::string triaxial_summary, permeability_summary;
  double compressibility = 0, dilation = 0, permeability = 0;
  double row_height = 0;  // [m] height of the bin row examined (0: a quarter of the column height)
};

nlohmann::json analyze_output(const std::string& output_dir, const AnalyzeOptions& options);

}  // namespace shoal::sim
