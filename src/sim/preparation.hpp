// The column preparation ([preparation] in the scene): pour and settle until the kinetic
// energy is below rest_kinetic_energy (from rest_check_after on), trim the grains above
// trim_height, settle again for rest_check_after, stop ("prepared"). summary.json's
// "preparation" reports the packing fractions and names packing.h5: the last frame with the
// settled packing's grain-grain springs, which collapse scenes load.
#pragma once

#include "sim/observer.hpp"

namespace shoal::sim {

template <class ExecSpace>
class Preparation final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  explicit Preparation(const core::PreparationSpec& spec) : spec_(spec) {}
  void after_log(Sim& sim, const LogRow& row) override;
  std::string progress_note(const Sim& sim) const override;
  /// "run.prep_phase", "run.trimmed" and slot 3 of "run.observers" (the trim time).
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "preparation"; writes packing.h5 once prepared.
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  core::PreparationSpec spec_;
  int phase_ = 0;  // 0: pour and settle; 1: trimmed, settling again
  double t_trim_ = -1;
  std::size_t trimmed_ = 0;
  double kinetic_ = 0;  // at the last log row [J]
};

}  // namespace shoal::sim
