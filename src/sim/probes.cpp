#include "sim/probes.hpp"

#include <algorithm>
#include <iomanip>
#include <sstream>
#include <stdexcept>

#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

template <class ExecSpace>
ProbeLog<ExecSpace>::ProbeLog(const std::vector<core::ProbeSpec>& probes, const std::string& csv_path, double early_start,
                   double early_length, double late_start, bool append)
    : probes_(probes), stats_(probes.size()), early_start_(early_start), early_end_(early_start + early_length),
      late_start_(late_start) {
  for (const auto& p : probes_) points_.push_back(p.position);
  if (probes_.empty() || !parallel::world().root()) return;
  csv_.open(csv_path, append ? std::ios::app : std::ios::trunc);
  if (!csv_) throw std::runtime_error("shoal::io: cannot write " + csv_path);
  if (append) return;
  csv_ << "time_s";
  for (const auto& p : probes_)
    csv_ << ',' << p.name << "_excess_pressure_Pa," << p.name << "_pressure_Pa," << p.name << "_fluid_fraction,"
         << p.name << "_ux_m_per_s," << p.name << "_uy_m_per_s," << p.name << "_uz_m_per_s," << p.name
         << "_permeability_darcy_m2," << p.name << "_permeability_drag_m2";
  csv_ << '\n';
}

template <class ExecSpace>
void ProbeLog<ExecSpace>::record(double time, const std::vector<coupling::ProbeSample>& samples) {
  if (probes_.empty()) return;
  std::ostringstream row;
  row << std::setprecision(10) << time;
  for (std::size_t k = 0; k < probes_.size(); ++k) {
    const auto& s = samples[k];
    row << ',' << s.excess_pressure << ',' << s.pressure << ',' << s.fluid_fraction << ',' << s.velocity[0] << ','
         << s.velocity[1] << ',' << s.velocity[2] << ',' << s.permeability_darcy << ',' << s.permeability_drag;
    Stats& st = stats_[k];
    const double p = s.excess_pressure;
    st.min = st.n == 0 ? p : std::min(st.min, p);
    st.max = st.n == 0 ? p : std::max(st.max, p);
    st.last = p;
    st.last_eps = s.fluid_fraction;
    ++st.n;
    if (time >= early_start_ && time <= early_end_) {
      st.early_sum += p;
      ++st.early_n;
    }
    if (time >= late_start_) {
      st.late_sum += p;
      ++st.late_n;
    }
  }
  row << '\n';
  if (csv_.is_open()) {
    csv_ << row.str();
    csv_.flush();
  }
}

template <class ExecSpace>
nlohmann::json ProbeLog<ExecSpace>::summary() const {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t k = 0; k < probes_.size(); ++k) {
    const Stats& st = stats_[k];
    nlohmann::json p;
    p["position_m"] = probes_[k].position;
    p["excess_pressure_early_mean_Pa"] = st.early_n > 0 ? st.early_sum / double(st.early_n) : 0.0;
    p["early_window_s"] = {early_start_, early_end_};
    p["excess_pressure_late_mean_Pa"] = st.late_n > 0 ? st.late_sum / double(st.late_n) : st.last;
    p["late_window_start_s"] = late_start_;
    p["excess_pressure_min_Pa"] = st.min;
    p["excess_pressure_max_Pa"] = st.max;
    p["excess_pressure_final_Pa"] = st.last;
    p["fluid_fraction_final"] = st.last_eps;
    p["samples"] = st.n;
    j[probes_[k].name] = p;
  }
  return j;
}

template <class ExecSpace>
void ProbeLog<ExecSpace>::save(io::Checkpoint& c) const {
  std::vector<double> r;
  std::vector<std::int64_t> k;
  for (const Stats& st : stats_) {
    r.insert(r.end(), {st.min, st.max, st.last, st.early_sum, st.late_sum, st.last_eps});
    k.insert(k.end(), {st.early_n, st.late_n, st.n});
  }
  c.reals["probes.stats"] = r;
  c.ints["probes.counts"] = k;
}

template <class ExecSpace>
void ProbeLog<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  if (probes_.empty()) return;
  const auto& r = c.array("probes.stats");
  const auto& k = c.int_array("probes.counts");
  if (r.size() != 6 * stats_.size() || k.size() != 3 * stats_.size())
    throw std::runtime_error("shoal::io: the checkpoint's probes differ from the scene's");
  for (std::size_t p = 0; p < stats_.size(); ++p) {
    Stats& st = stats_[p];
    st.min = r[6 * p];
    st.max = r[6 * p + 1];
    st.last = r[6 * p + 2];
    st.early_sum = r[6 * p + 3];
    st.late_sum = r[6 * p + 4];
    st.last_eps = r[6 * p + 5];
    st.early_n = k[3 * p];
    st.late_n = k[3 * p + 1];
    st.n = k[3 * p + 2];
  }
}

template <class ExecSpace>
void ProbeLog<ExecSpace>::sample(Sim& sim, LogRow&) {
  if (!probes_.empty()) record(sim.dem().time(), sim.coupled()->sample(points_));
}

template <class ExecSpace>
void ProbeLog<ExecSpace>::summary(nlohmann::json& j, Sim&) {
  if (!probes_.empty()) j["probes"] = summary();
}

#define SHOAL_INSTANTIATE_PROBES(SPACE) template class ProbeLog<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_PROBES)

}  // namespace shoal::sim
