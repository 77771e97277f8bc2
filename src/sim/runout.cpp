#include "sim/runout.hpp"

#include <cmath>
#include <cstdio>

#include "kernels/kokkos_compat.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

template <class ExecSpace>
void RunoutTracker<ExecSpace>::columns(std::string& header) const {
  header += ",front_position_m,deposit_height_m";
}

template <class ExecSpace>
void RunoutTracker<ExecSpace>::sample(Sim& sim, LogRow& row) {
  const auto& ro = spec_;
  deposit_ = analysis::deposit_profile(sim.dem(), ro.flow_axis, ro.up_axis, ro.bin, ro.packing, ro.threshold, ro.median_bins);
  row.add(deposit_.front);
  row.add(deposit_.height);
}

template <class ExecSpace>
void RunoutTracker<ExecSpace>::after_log(Sim& sim, const LogRow&) {
  const auto& ro = spec_;
  const double t = sim.dem().time();
  if (!(ro.stop_when_still > 0 && t >= ro.still_after)) return;
  const bool moved = std::fabs(deposit_.front - still_front_) > ro.still_front_tolerance ||
                     std::fabs(deposit_.height - still_height_) > 0.01 * ro.column_height;
  if (still_since_ < 0 || moved) {
    still_since_ = t;
    still_front_ = deposit_.front;
    still_height_ = deposit_.height;
  } else if (t - still_since_ >= ro.stop_when_still) {
    sim.stop("deposit_at_rest");
  }
}

template <class ExecSpace>
std::string RunoutTracker<ExecSpace>::progress_note(const Sim& sim) const {
  const auto& ro = spec_;
  if (!(ro.stop_when_still > 0) || sim.scene().preparation.enabled) return {};
  const double t = sim.dem().time();
  char note[256];
  if (still_since_ >= 0 && t >= ro.still_after)
    std::snprintf(note, sizeof note, "[front %.4g m, still for %.3g of %.3g s]", deposit_.front, t - still_since_,
                  ro.stop_when_still);
  else
    std::snprintf(note, sizeof note, "[front %.4g m, stops when still after t = %.3g s]", deposit_.front,
                  ro.still_after);
  return note;
}

template <class ExecSpace>
void RunoutTracker<ExecSpace>::save(io::Checkpoint& c) const {
  auto& slots = c.reals["run.observers"];
  slots.resize(4, 0.0);
  slots[0] = still_since_;
  slots[1] = still_front_;
  slots[2] = still_height_;
}

template <class ExecSpace>
void RunoutTracker<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  const auto& slots = c.array("run.observers");
  still_since_ = slots.at(0);
  still_front_ = slots.at(1);
  still_height_ = slots.at(2);
}

template <class ExecSpace>
void RunoutTracker<ExecSpace>::summary(nlohmann::json& j, Sim& sim) {
  const auto& ro = spec_;
  const double front = deposit_.front;
  j["front_position_final_m"] = front;
  j["runout_Lf_over_Li"] = (front - ro.origin) / ro.column_length;
  j["height_Hf_over_Hi"] = deposit_.height / ro.column_height;
  j["t_stop_s"] = sim.dem().time();
  j["runout"] = {{"bin_m", ro.bin},
                 {"packing", ro.packing},
                 {"threshold_m", ro.threshold},
                 {"median_bins", ro.median_bins},
                 {"still_front_tolerance_m", ro.still_front_tolerance},
                 {"origin_m", ro.origin},
                 {"column_length_m", ro.column_length},
                 {"column_height_m", ro.column_height},
                 {"definition",
                  "front: far edge of the contiguous run of bins, from the thickest downstream, whose "
                  "median-filtered deposit thickness is at least threshold"}};
}

#define SHOAL_INSTANTIATE_RUNOUT(SPACE) template class RunoutTracker<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_RUNOUT)

}  // namespace shoal::sim
