// Rules that end a run before t_end, read at every log row from global values: bad numbers
// (the non-finite guard) and the kinetic energy falling below time.stop_kinetic_energy. The
// deposit's at-rest rule lives with the runout tracker, the preparation's with the protocol.
#pragma once

#include "sim/observer.hpp"

namespace shoal::sim {

/// A blown-up run stops at once, keeping its last good frame and checkpoint, and says what
/// went bad where (summary.json "error", stopped_by "non_finite").
template <class ExecSpace>
class NonFiniteGuard final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  void after_log(Sim& sim, const LogRow& row) override;
  /// "error" after a failure.
  void summary(nlohmann::json& j, Sim& sim) override;
};

/// time.stop_kinetic_energy: stops once the grains' kinetic energy is below it, from
/// time.stop_check_after on (stopped_by "kinetic_energy").
template <class ExecSpace>
class KineticEnergyStop final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  void after_log(Sim& sim, const LogRow& row) override;
  std::string progress_note(const Sim& sim) const override;

 private:
  double kinetic_ = 0;  // at the last log row [J]
};

}  // namespace shoal::sim
