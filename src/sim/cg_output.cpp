#include "sim/cg_output.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <sstream>

#include <Kokkos_Timer.hpp>

#include "io/hdf5_io.hpp"
#include "analysis/grain_stress.hpp"
#include "parallel/communicator.hpp"
#include "sim/simulation.hpp"

namespace shoal::sim {

analysis::CgSettings cg_settings(const core::Scene& scene) {
  analysis::CgSettings s;
  s.bins = scene.coarse_grain.bins;
  s.lo = scene.lo;
  s.hi = scene.hi;
  s.periodic = scene.periodic;
  s.grain_density = scene.particles.material.density;
  s.fluid_viscosity = scene.fluid.enabled ? scene.fluid.viscosity
                                          : (scene.shear_cell.enabled ? scene.shear_cell.affine_fluid_viscosity : 0.0);
  s.alpha = scene.coarse_grain.alpha;
  s.min_grains = scene.coarse_grain.min_grains;
  s.kinetic = scene.coarse_grain.kinetic;
  return s;
}

namespace {
// Probe columns of cg_probes.csv, per probe.
const std::vector<std::pair<std::string, int>>& probe_columns() {
  using namespace analysis;
  static const std::vector<std::pair<std::string, int>> c = {
      {"friction", kFriction},          {"normalised_pore_pressure", kNormalisedPorePressure},
      {"effective_normal_stress_Pa", kEffectiveNormalStress}, {"shear_stress_Pa", kShearStress},
      {"excess_pore_pressure_Pa", kExcessPorePressure}, {"deviatoric_strain_rate_per_s", kDeviatoricRate},
      {"volumetric_strain_rate_per_s", kVolumetricRate}, {"packing_fraction", kPhi},
      {"inertial_number", kInertial},   {"viscous_number", kViscous}};
  return c;
}
}  // namespace

std::string cg_probe_header(const std::vector<core::ProbeSpec>& probes) {
  std::string h = "time_s";
  for (const auto& p : probes) {
    for (const auto& c : probe_columns()) h += "," + p.name + "_" + c.first;
    h += "," + p.name + "_volumetric_strain," + p.name + "_deviatoric_strain";
  }
  return h + "\n";
}

template <class Grainer>
std::string cg_probe_row(double time, const Grainer& cg, const std::vector<int>& bins,
                         const analysis::StrainTracker& strain) {
  std::ostringstream row;
  row << std::setprecision(10) << time;
  for (std::size_t k = 0; k < bins.size(); ++k) {
    for (const auto& c : probe_columns()) row << ',' << cg.value(bins[k], c.second);
    row << ',' << strain.volumetric[k] << ',' << strain.deviatoric[k];
  }
  row << '\n';
  return row.str();
}

template <class ExecSpace>
CgOutput<ExecSpace>::CgOutput(const core::Scene& scene, const std::string& out_dir, bool append)
    : scene_(scene),
      out_dir_(out_dir),
      grainer_(cg_settings(scene)),
      xdmf_((std::filesystem::path(out_dir) / "cg.xmf").string()) {
  for (const auto& p : scene.probes) probe_bins_.push_back(grainer_.bin_of(p.position));
  const auto path = std::filesystem::path(out_dir) / "cg_probes.csv";
  if (!scene.probes.empty() && parallel::world().root()) {
    csv_.open(path, append ? std::ios::app : std::ios::trunc);
    if (!csv_) throw std::runtime_error("shoal::io: cannot write " + path.string());
    if (!append) csv_ << cg_probe_header(scene.probes);
  }
}

template <class ExecSpace>
void CgOutput<ExecSpace>::record(dem::DemSystem<ExecSpace>& dem, const coupling::CoupledSystem<ExecSpace>* coupled) {
  const auto stress = analysis::grain_stress(dem);
  auto& p = dem.particles();
  std::vector<double> pore, excess;
  if (coupled) {
    const auto samples = coupled->sample(grainer_.bin_centres());
    for (const auto& s : samples) {
      pore.push_back(s.pressure);
      excess.push_back(s.excess_pressure);
    }
  }
  // The owned rows (a distributed run's ghosts follow them); the bins are summed over processes.
  grainer_.compute(p.x, p.v, p.radius, stress, p.mass_per_cubed_radius, pore, excess, static_cast<int>(dem.size()));
  char name[64];
  std::snprintf(name, sizeof name, "cg_%06d.h5", frames_++);
  const io::GridFrame frame = grainer_.frame(dem.time(), dem.steps());
  const bool root = parallel::world().root();
  if (root) {
    io::write_grid_frame((std::filesystem::path(out_dir_) / name).string(), frame);
    xdmf_.add(name, frame);
    xdmf_.write();
  }
  if (probe_bins_.empty()) return;
  std::vector<double> vol, dev;
  for (int b : probe_bins_) {
    vol.push_back(grainer_.value(b, analysis::kVolumetricRate));
    dev.push_back(grainer_.value(b, analysis::kDeviatoricRate));
  }
  strain_.add(dem.time(), vol, dev);
  const std::string row = cg_probe_row(dem.time(), grainer_, probe_bins_, strain_);
  if (root) {
    csv_ << row;
    csv_.flush();
  }
}

template <class ExecSpace>
void CgOutput<ExecSpace>::record(Sim& sim) {
  Kokkos::Timer t;
  record(sim.dem(), sim.coupled());
  sim.add_output_time(t.seconds());
}

template <class ExecSpace>
void CgOutput<ExecSpace>::start(Sim& sim) {
  every_ = scene_.coarse_grain.interval > 0 ? sim.steps_per(scene_.coarse_grain.interval) : 0;
  if (!sim.restarted()) record(sim);
}

template <class ExecSpace>
void CgOutput<ExecSpace>::after_step(Sim& sim) {
  const std::int64_t s = sim.dem().steps();
  if (every_ > 0 && s % every_ == 0 && s != sim.total_steps()) record(sim);
}

template <class ExecSpace>
void CgOutput<ExecSpace>::finish(Sim& sim) {
  record(sim);
}

template <class ExecSpace>
void CgOutput<ExecSpace>::summary(nlohmann::json& j, Sim&) {
  j["coarse_grain"] = summary();
}

template <class ExecSpace>
nlohmann::json CgOutput<ExecSpace>::summary() const {
  nlohmann::json j;
  j["frames"] = frames_;
  j["bins"] = scene_.coarse_grain.bins;
  j["bin_size_m"] = grainer_.spacing();
  j["kinetic_stress"] = scene_.coarse_grain.kinetic;
  j["alpha"] = scene_.coarse_grain.alpha;
  j["definitions"] =
      "stress compression positive from the contact (Love-Weber) moments; P = tr/3; tau = sqrt(s:s/2); "
      "friction = tau/sigma'_n with sigma'_n = P (the contact stress is the effective stress); "
      "gamma_dot = sqrt(2 D':D'); I = gamma_dot d/sqrt(P/rho_s); I_v = mu_f gamma_dot/P; K = I_v + alpha I^2; "
      "normalised pore pressure = excess pore pressure / sigma'_n";
  nlohmann::json probes = nlohmann::json::object();
  for (std::size_t k = 0; k < probe_bins_.size(); ++k)
    probes[scene_.probes[k].name] = {
        {"volumetric_strain", k < strain_.volumetric.size() ? strain_.volumetric[k] : 0.0},
        {"deviatoric_strain", k < strain_.deviatoric.size() ? strain_.deviatoric[k] : 0.0}};
  j["accumulated_strain_at_probes"] = probes;
  return j;
}

template <class ExecSpace>
void CgOutput<ExecSpace>::save(io::Checkpoint& c) const {
  c.set_int("cg.frames", frames_);
  c.reals["cg.strain"] = strain_.volumetric;
  c.reals["cg.strain"].insert(c.reals["cg.strain"].end(), strain_.deviatoric.begin(), strain_.deviatoric.end());
  c.reals["cg.last_rates"] = strain_.last_vol_rate;
  c.reals["cg.last_rates"].insert(c.reals["cg.last_rates"].end(), strain_.last_dev_rate.begin(),
                                  strain_.last_dev_rate.end());
  c.set("cg.last_time", strain_.last_time);
}

template <class ExecSpace>
void CgOutput<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  frames_ = static_cast<int>(c.integer("cg.frames"));
  const auto& s = c.array("cg.strain");
  const auto& r = c.array("cg.last_rates");
  const std::size_t n = s.size() / 2;
  strain_.volumetric.assign(s.begin(), s.begin() + long(n));
  strain_.deviatoric.assign(s.begin() + long(n), s.end());
  strain_.last_vol_rate.assign(r.begin(), r.begin() + long(r.size() / 2));
  strain_.last_dev_rate.assign(r.begin() + long(r.size() / 2), r.end());
  strain_.last_time = c.real("cg.last_time");
  if (!parallel::world().root()) return;
  for (int k = 0; k < frames_; ++k) {
    char name[64];
    std::snprintf(name, sizeof name, "cg_%06d.h5", k);
    const auto path = std::filesystem::path(out_dir_) / name;
    if (std::filesystem::exists(path)) xdmf_.add(name, io::read_grid_frame(path.string()));
  }
  if (frames_ > 0) xdmf_.write();
}

#define SHOAL_INSTANTIATE_CG_OUTPUT(SPACE)                                                                   \
  template class CgOutput<SPACE>;                                                                          \
  template std::string cg_probe_row(double, const analysis::CoarseGrainer<SPACE>&, const std::vector<int>&, \
                                    const analysis::StrainTracker&);
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_CG_OUTPUT)

}  // namespace shoal::sim
