// Fluid probes of a CFD-DEM run ([[probe]] in the scene): one row per log time in
// probes.csv (excess and total pressure, eps, fluid velocity, the local permeability from the
// Darcy flux and from the drag law) and per-probe statistics of the excess pore pressure for
// summary.json.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scene.hpp"
#include "coupling/coupled_system.hpp"
#include "io/checkpoint.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

template <class ExecSpace>
class ProbeLog final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  /// early_start: start of the "early" window (the first gate opening, or 0), early_length long;
  /// late_start: the late (steady-state) window runs from there to the end of the run.
  /// append: a restarted run continues the existing probes.csv (no new header).
  ProbeLog(const std::vector<core::ProbeSpec>& probes, const std::string& csv_path, double early_start,
           double early_length, double late_start, bool append = false);
  bool empty() const { return probes_.empty(); }
  const std::vector<std::array<double, 3>>& points() const { return points_; }
  void record(double time, const std::vector<coupling::ProbeSample>& samples);
  /// {"<name>": {position_m, excess_pressure_{early_mean,late_mean,min,max,final}_Pa, ...}}.
  nlohmann::json summary() const;
  /// Log rows: a probes.csv row from the fluid at the probes.
  void sample(Sim& sim, LogRow& row) override;
  /// Restart: the statistics so far ("probes." keys).
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "probes".
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  struct Stats {
    double min = 0, max = 0, last = 0, early_sum = 0, late_sum = 0, last_eps = 0;
    long early_n = 0, late_n = 0, n = 0;
  };
  std::vector<core::ProbeSpec> probes_;
  std::vector<std::array<double, 3>> points_;
  std::vector<Stats> stats_;
  std::ofstream csv_;  // root only
  double early_start_, early_end_, late_start_;
};

}  // namespace shoal::sim
