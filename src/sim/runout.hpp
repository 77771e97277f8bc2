// Runout of a collapsing column ([runout] in the scene): at every log row the deposit's
// front and height (timeseries.csv front_position_m, deposit_height_m), and the at-rest rule:
// with runout.stop_when_still, the run stops once the front has stayed within
// still_front_tolerance (default two bins) and the height within 1% of the column height for
// stop_when_still seconds, from still_after on (robust to the few grains that roll on without
// rolling resistance).
#pragma once

#include "analysis/deposit.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

template <class ExecSpace>
class RunoutTracker final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  explicit RunoutTracker(const core::RunoutSpec& spec) : spec_(spec) {}
  void columns(std::string& header) const override;
  void sample(Sim& sim, LogRow& row) override;
  void after_log(Sim& sim, const LogRow& row) override;
  std::string progress_note(const Sim& sim) const override;
  /// Slots 0-2 of "run.observers": the at-rest watch (since, front, height).
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// front_position_final_m, runout_Lf_over_Li, height_Hf_over_Hi, t_stop_s, runout.
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  core::RunoutSpec spec_;
  analysis::DepositProfile deposit_;  // at the last log row
  double still_since_ = -1, still_front_ = 0, still_height_ = 0;
};

}  // namespace shoal::sim
