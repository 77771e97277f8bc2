#include "sim/stop_rules.hpp"

#include <cmath>
#include <cstdio>

#include "kernels/kokkos_compat.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

template <class ExecSpace>
void NonFiniteGuard<ExecSpace>::after_log(Sim& sim, const LogRow& row) {
  const auto& d = row.diagnostics;
  auto* fluid = sim.fluid();
  const double fluid_ke = fluid ? fluid->kinetic_energy() : 0.0;
  const char* bad = !std::isfinite(d.kinetic())            ? "grain kinetic energy"
                    : !std::isfinite(d.max_speed)          ? "largest grain speed"
                    : !std::isfinite(d.potential_elastic)  ? "elastic energy"
                    : !std::isfinite(fluid_ke)             ? "fluid kinetic energy"
                                                           : nullptr;
  if (!bad) return;
  char msg[256];
  std::snprintf(msg, sizeof msg, "the %s became non-finite at step %lld (t = %.6g s)", bad,
                static_cast<long long>(sim.dem().steps()), sim.dem().time());
  sim.fail(msg);
}

template <class ExecSpace>
void NonFiniteGuard<ExecSpace>::summary(nlohmann::json& j, Sim& sim) {
  if (sim.failed()) j["error"] = sim.failure();
}

template <class ExecSpace>
void KineticEnergyStop<ExecSpace>::after_log(Sim& sim, const LogRow& row) {
  const auto& ts = sim.scene().time;
  kinetic_ = row.diagnostics.kinetic();
  if (sim.dem().time() >= ts.stop_check_after && kinetic_ < ts.stop_kinetic_energy) sim.stop("kinetic_energy");
}

template <class ExecSpace>
std::string KineticEnergyStop<ExecSpace>::progress_note(const Sim& sim) const {
  if (sim.scene().preparation.enabled) return {};  // the preparation's note says it all
  const auto& ts = sim.scene().time;
  char note[256];
  std::snprintf(note, sizeof note, "[KE %.2g J, stops below %.2g J after t = %.3g s]", kinetic_,
                ts.stop_kinetic_energy, ts.stop_check_after);
  return note;
}

#define SHOAL_INSTANTIATE_STOP_RULES(SPACE) \
  template class NonFiniteGuard<SPACE>;     \
  template class KineticEnergyStop<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_STOP_RULES)

}  // namespace shoal::sim
