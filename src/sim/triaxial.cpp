#include "sim/triaxial.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <stdexcept>

#include "parallel/communicator.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

namespace {
/// Least-squares slope of y on x and its standard error.
std::pair<double, double> slope(const std::vector<double>& x, const std::vector<double>& y) {
  const double n = double(x.size());
  if (x.size() < 2) return {std::nan(""), std::nan("")};
  double mx = 0, my = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    mx += x[k] / n;
    my += y[k] / n;
  }
  double sxx = 0, sxy = 0;
  for (std::size_t k = 0; k < x.size(); ++k) {
    sxx += (x[k] - mx) * (x[k] - mx);
    sxy += (x[k] - mx) * (y[k] - my);
  }
  const double b = sxy / sxx;
  double ssr = 0;
  for (std::size_t k = 0; k < x.size(); ++k) ssr += std::pow(y[k] - my - b * (x[k] - mx), 2);
  const double se = x.size() > 2 ? std::sqrt(ssr / (n - 2) / sxx) : 0.0;
  return {b, se};
}
}  // namespace

template <class ExecSpace>
Triaxial<ExecSpace>::Triaxial(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, const std::string& csv_path,
                              bool append)
    : spec_(scene.triaxial),
      dt_(scene.time.dt),
      scene_contact_friction_(scene.contact.friction),
      scene_contact_rolling_(scene.contact.rolling_friction) {
  const auto& names = dem.wall_names();
  const char* axes = "xyz";
  for (int a = 0; a < 3; ++a)
    for (std::size_t k = 0; k < names.size(); ++k) {
      if (names[k] == std::string(1, axes[a]) + "_lo") lo_[a] = int(k);
      if (names[k] == std::string(1, axes[a]) + "_hi") hi_[a] = int(k);
    }
  for (int a = 0; a < 3; ++a)
    if (lo_[a] < 0 || hi_[a] < 0) throw std::runtime_error("shoal: [triaxial] needs the six domain walls");
  solid_volume_ = dem.solid_volume();
  if (spec_.preparation) {
    dem.set_grain_friction(spec_.preparation_friction, spec_.preparation_rolling_friction);
    aids_on_ = true;
  }
  if (!parallel::world().root()) return;
  csv_.open(csv_path, append ? std::ios::app : std::ios::trunc);
  if (!csv_) throw std::runtime_error("shoal::io: cannot write " + csv_path);
  if (!append) csv_ << "time_s,stage,sigma_axial_Pa,sigma_lateral_Pa,p_Pa,q_Pa,eps_v,eps_a\n";
}

template <class ExecSpace>
typename Triaxial<ExecSpace>::Point Triaxial<ExecSpace>::measure(dem::DemSystem<ExecSpace>& dem) const {
  const auto f = dem.wall_forces();
  double len[3], sigma[3];
  for (int a = 0; a < 3; ++a) len[a] = dem.wall_position(hi_[a]) - dem.wall_position(lo_[a]);
  for (int a = 0; a < 3; ++a) {
    const double area = len[(a + 1) % 3] * len[(a + 2) % 3];
    // Both walls of the pair, averaged (the specimen pushes them apart).
    sigma[a] = 0.5 * (std::fabs(f[std::size_t(hi_[a])][std::size_t(a)]) + std::fabs(f[std::size_t(lo_[a])][std::size_t(a)])) / area;
  }
  Point pt;
  const int ax = spec_.axis;
  pt.sigma1 = sigma[ax];
  pt.sigma3 = 0.5 * (sigma[(ax + 1) % 3] + sigma[(ax + 2) % 3]);
  pt.p = (sigma[0] + sigma[1] + sigma[2]) / 3;
  pt.q = pt.sigma1 - pt.sigma3;
  const double volume = len[0] * len[1] * len[2];
  pt.eps_v = reference_set_ ? (volume0_ - volume) / volume0_ : 0.0;
  pt.eps_a = reference_set_ ? (length0_ - len[ax]) / length0_ : 0.0;
  return pt;
}

template <class ExecSpace>
void Triaxial<ExecSpace>::before_step(Sim& sim) {
  auto& dem = sim.dem();
  if (finished_) return;
  const double t = dem.time(), dt = dt_;
  const auto f = dem.wall_forces();
  const int n_stages = int(spec_.stresses.size());
  const bool shearing = stage_ >= n_stages;
  for (int a = 0; a < 3; ++a) {
    const int k = hi_[a];
    const double len = dem.wall_position(k) - dem.wall_position(lo_[a]);
    double v = 0;
    if (shearing && a == spec_.axis) {
      v = -spec_.shear_rate * len;  // strain-controlled: inward
    } else {
      const double target = shearing ? spec_.shear_confinement : stage_target();
      const double area = (dem.wall_position(hi_[(a + 1) % 3]) - dem.wall_position(lo_[(a + 1) % 3])) *
                          (dem.wall_position(hi_[(a + 2) % 3]) - dem.wall_position(lo_[(a + 2) % 3]));
      double force = std::fabs(f[std::size_t(k)][std::size_t(a)]);
      // Both walls: the pair's mean (a specimen compacted from a gas jams at one wall first).
      if (spec_.servo_both) force = 0.5 * (force + std::fabs(f[std::size_t(lo_[a])][std::size_t(a)]));
      const double error = std::clamp((force / area - target) / target, -1.0, 1.0);
      v = spec_.servo_rate * len * error;  // too much stress: the wall backs off
      // A gas (under a tenth of the target): close at the compaction rate; near the target the
      // gain stays servo_rate (a high gain oscillates once the stress wave's crossing time
      // L/c approaches the servo's time target/(servo_rate M), M the specimen's modulus).
      if (spec_.compaction_rate > 0 && error < -0.9) v = -spec_.compaction_rate * len;
    }
    if (spec_.servo_both) {  // each wall takes half the length change
      const int kl = lo_[a];
      dem.move_wall(kl, dem.wall_position(kl) - 0.5 * v * dt, -0.5 * v);
      v *= 0.5;
    }
    dem.move_wall(k, dem.wall_position(k) + v * dt, v);
  }
  // Stage bookkeeping.
  if (!shearing) {
    const double into = t - stage_start_;
    if (into >= 0.8 * spec_.stage_time) {
      const Point pt = measure(dem);
      sum_.p += pt.p;
      sum_.q += pt.q;
      sum_.eps_v += pt.eps_v;
      sum_.eps_a += pt.eps_a;
      sum_.sigma1 += pt.sigma1;
      sum_.sigma3 += pt.sigma3;
      sum_n_ += 1;
    }
    const double target = stage_target();
    // Held: the axial and the lateral stress (not only their mean) within 2% of the target. The
    // aided hold at a preparation stress is no measurement, and an aided loose packing creeps
    // there (the 50 d specimen's axial stress lagged 4-8% behind its servo at 2 kPa for 40 ms):
    // the mean within 5% and each axis within 10% take the aids off.
    const bool preparing = aids_on_ && spec_.preparation_stress > 0;
    const double tol_axis = preparing ? 0.10 : 0.02;
    const bool off = sum_n_ > 0 && (std::fabs(sum_.sigma1 / sum_n_ - target) > tol_axis * target ||
                                    std::fabs(sum_.sigma3 / sum_n_ - target) > tol_axis * target ||
                                    (preparing && std::fabs(sum_.p / sum_n_ - target) > 0.05 * target));
    if (into >= spec_.stage_time && off) {
      // Not settled at the target yet (the loading stage from a loose packing takes longer): average anew.
      sum_ = Point{};
      sum_n_ = 0;
      stage_start_ = t - 0.8 * spec_.stage_time;
    } else if (into >= spec_.stage_time && aids_on_) {
      // The specimen holds its first stress with the preparation aids: take them off and hold again.
      double volume = 1;
      for (int a = 0; a < 3; ++a) volume *= dem.wall_position(hi_[a]) - dem.wall_position(lo_[a]);
      packing_aided_ = solid_volume_ / volume;
      dem.set_grain_friction(scene_contact_friction_, scene_contact_rolling_);
      aids_on_ = false;
      sum_ = Point{};
      sum_n_ = 0;
      stage_start_ = t;
    } else if (into >= spec_.stage_time) {
      Point avg{sum_.p / sum_n_, sum_.q / sum_n_, sum_.eps_v / sum_n_, sum_.eps_a / sum_n_, sum_.sigma1 / sum_n_,
                sum_.sigma3 / sum_n_};
      if (!reference_set_) {
        // The end of the loading stage is the reference state of the strains.
        volume0_ = 1;
        for (int a = 0; a < 3; ++a) volume0_ *= dem.wall_position(hi_[a]) - dem.wall_position(lo_[a]);
        length0_ = dem.wall_position(hi_[spec_.axis]) - dem.wall_position(lo_[spec_.axis]);
        packing_loaded_ = solid_volume_ / volume0_;
        reference_set_ = true;
        avg.eps_v = 0;
        avg.eps_a = 0;
      }
      stage_points_.push_back(avg);
      sum_ = Point{};
      sum_n_ = 0;
      ++stage_;
      stage_start_ = t;
      if (stage_ >= n_stages) {
        shear_start_ = t;
        // The shear's strains count from its own start.
        volume0_ = 1;
        for (int a = 0; a < 3; ++a) volume0_ *= dem.wall_position(hi_[a]) - dem.wall_position(lo_[a]);
        length0_ = dem.wall_position(hi_[spec_.axis]) - dem.wall_position(lo_[spec_.axis]);
        shear_points_.push_back(measure(dem));  // the shear's starting point (strains zero)
        if (spec_.shear_rate <= 0) finished_ = true;
      }
    }
  } else {
    const Point pt = measure(dem);
    if (pt.eps_a >= spec_.shear_strain) finished_ = true;
  }
}

template <class ExecSpace>
void Triaxial<ExecSpace>::after_log(Sim& sim, const LogRow&) {
  auto& dem = sim.dem();
  const Point pt = measure(dem);
  const bool shearing = stage_ >= int(spec_.stresses.size());
  if (shearing && !finished_) shear_points_.push_back(pt);
  if (csv_.is_open()) {
    csv_ << std::setprecision(10) << dem.time() << ',' << stage_ << ',' << pt.sigma1 << ',' << pt.sigma3 << ','
         << pt.p << ',' << pt.q << ',' << pt.eps_v << ',' << pt.eps_a << '\n';
    csv_.flush();
  }
  if (finished_) sim.stop("triaxial_done");
}

template <class ExecSpace>
nlohmann::json Triaxial<ExecSpace>::summary() const {
  nlohmann::json j;
  nlohmann::json stages = nlohmann::json::array();
  for (const auto& s : stage_points_)
    stages.push_back({{"mean_stress_Pa", s.p}, {"eps_v", s.eps_v}, {"q_Pa", s.q}});
  j["isotropic_stages"] = stages;
  if (packing_loaded_ > 0) j["packing_fraction_loaded"] = packing_loaded_;
  if (packing_aided_ > 0) {
    j["packing_fraction_with_aids"] = packing_aided_;
    j["preparation_friction"] = spec_.preparation_friction;
    j["preparation_rolling_friction"] = spec_.preparation_rolling_friction;
    j["preparation_stress_Pa"] = spec_.preparation_stress > 0 ? spec_.preparation_stress : spec_.stresses.front();
  }
  // Unloading: every stage after the first.
  std::vector<double> p, ev;
  for (std::size_t k = 1; k < stage_points_.size(); ++k) {
    p.push_back(stage_points_[k].p);
    ev.push_back(stage_points_[k].eps_v);
  }
  if (!stage_points_.empty()) {
    p.insert(p.begin(), stage_points_[0].p);  // the unloading starts from the loaded state
    ev.insert(ev.begin(), 0.0);
  }
  const auto [E, E_se] = slope(p, ev);
  j["compressibility_E_per_Pa"] = E;
  j["compressibility_standard_error_per_Pa"] = E_se;
  if (!p.empty()) j["compressibility_range_Pa"] = {*std::min_element(p.begin(), p.end()), *std::max_element(p.begin(), p.end())};
  if (!shear_points_.empty()) {
    double qmax = 0;
    for (const auto& s : shear_points_) qmax = std::max(qmax, s.q);
    std::vector<double> q, v;
    const double q0 = shear_points_.front().q;
    for (const auto& s : shear_points_)
      if (s.q <= 0.5 * qmax || q.size() < 3) {  // at least three points: a fast rise
        q.push_back(s.q - q0);
        v.push_back(s.eps_v);
      }
    const auto [dv_dq, se] = slope(q, v);
    j["shear_dEps_v_dq_per_Pa"] = dv_dq;
    j["shear_fit_q_range_Pa"] = {q0, q0 + q.back()};
    j["shear_fit_points"] = q.size();
    j["peak_q_Pa"] = qmax;
    j["peak_friction_angle_deg"] =
        std::asin(qmax / (qmax + 2 * spec_.shear_confinement)) * 180 / M_PI;  // sin phi = (s1 - s3)/(s1 + s3)
    j["dilation_strength_beta"] = 1 + dv_dq / (2 * E);
    j["shear_samples"] = shear_points_.size();
    j["final_eps_v"] = shear_points_.back().eps_v;
    j["final_eps_a"] = shear_points_.back().eps_a;
  }
  j["definition"] =
      "eps_v = -dV/V0 (compression positive) from the wall positions; E = d eps_v/d p' over the unloading stages "
      "(stage means of the last fifth of each stage, once the axial and the lateral stress are within 2% of the target; the loaded state included); beta = 1 + (1/2E) d eps_v/d q "
      "over the drained shear up to half the peak q (strains from the shear's start)";
  return j;
}

template <class ExecSpace>
void Triaxial<ExecSpace>::save(io::Checkpoint& c) const {
  std::vector<double> s = {double(stage_), stage_start_, shear_start_, finished_ ? 1.0 : 0.0, reference_set_ ? 1.0 : 0.0,
                           volume0_, length0_, sum_n_, sum_.p, sum_.q, sum_.eps_v, sum_.eps_a, sum_.sigma1, sum_.sigma3,
                           aids_on_ ? 1.0 : 0.0, packing_aided_, packing_loaded_};
  c.reals["triaxial.state"] = s;
  std::vector<double> pts;
  for (const auto& pt : stage_points_) pts.insert(pts.end(), {pt.p, pt.q, pt.eps_v, pt.eps_a, pt.sigma1, pt.sigma3});
  c.reals["triaxial.stages"] = pts;
  pts.clear();
  for (const auto& pt : shear_points_) pts.insert(pts.end(), {pt.p, pt.q, pt.eps_v, pt.eps_a, pt.sigma1, pt.sigma3});
  c.reals["triaxial.shear"] = pts;
}

template <class ExecSpace>
void Triaxial<ExecSpace>::restore(const io::Checkpoint& c, Sim& sim) {
  auto& dem = sim.dem();
  const auto& s = c.array("triaxial.state");
  if (s.size() != 17) throw std::runtime_error("shoal::io: triaxial.state has the wrong size");
  stage_ = int(s.at(0));
  stage_start_ = s[1];
  shear_start_ = s[2];
  finished_ = s[3] > 0.5;
  reference_set_ = s[4] > 0.5;
  volume0_ = s[5];
  length0_ = s[6];
  sum_n_ = s[7];
  sum_ = Point{s[8], s[9], s[10], s[11], s[12], s[13]};
  aids_on_ = s[14] > 0.5;
  packing_aided_ = s[15];
  packing_loaded_ = s[16];
  if (!aids_on_) dem.set_grain_friction(scene_contact_friction_, scene_contact_rolling_);
  auto unpack = [](const std::vector<double>& v, std::vector<Point>& out) {
    out.clear();
    for (std::size_t k = 0; k + 5 < v.size(); k += 6) out.push_back(Point{v[k], v[k + 1], v[k + 2], v[k + 3], v[k + 4], v[k + 5]});
  };
  unpack(c.array("triaxial.stages"), stage_points_);
  unpack(c.array("triaxial.shear"), shear_points_);
}

template <class ExecSpace>
void Triaxial<ExecSpace>::summary(nlohmann::json& j, Sim&) {
  const nlohmann::json tj = summary();
  j["triaxial"] = tj;
  for (const char* key : {"compressibility_E_per_Pa", "dilation_strength_beta"})
    if (tj.contains(key)) j[key] = tj[key];
}

#define SHOAL_INSTANTIATE_TRIAXIAL(SPACE) template class Triaxial<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_TRIAXIAL)

}  // namespace shoal::sim
