#include "sim/shear_cell.hpp"

#include "analysis/grain_stress.hpp"
#include "parallel/communicator.hpp"
#include "sim/cg_output.hpp"
#include "sim/simulation.hpp"

#include <cmath>
#include <stdexcept>

namespace shoal::sim {

namespace {
analysis::CgSettings slab_settings(const core::Scene& scene) {
  // The run's coarse-graining settings, with slabs across the periodic axes: about 2 mean
  // diameters thick, or [coarse_grain]'s count along the gradient axis.
  analysis::CgSettings s = cg_settings(scene);
  const auto g = std::size_t(scene.shear_cell.gradient_axis);
  const double d = scene.particles.diameter > 0 ? scene.particles.diameter : 1e-3;
  s.bins = {1, 1, 1};
  s.bins[g] = scene.coarse_grain.enabled ? scene.coarse_grain.bins[g]
                                         : std::max(1, int(std::lround((scene.hi[g] - scene.lo[g]) / (2 * d))));
  return s;
}

// The constructor's reductions, outside it: CUDA forbids extended device lambdas in
// constructors.

/// Lowest and highest grain surface along axis g, and the sum of the diameters.
template <class ExecSpace, class Particles>
void layer_extent(const Particles& p, int g, double& lo, double& hi, double& dsum) {
  const auto x = p.x;
  const auto r = p.radius;
  Kokkos::parallel_reduce(
      "shoal::sim::shear_cell_extent", Kokkos::RangePolicy<ExecSpace>(0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& a, double& b, double& c) {
        if (x(i, g) - r(i) < a) a = x(i, g) - r(i);
        if (x(i, g) + r(i) > b) b = x(i, g) + r(i);
        c += 2 * r(i);
      },
      Kokkos::Min<double>(lo), Kokkos::Max<double>(hi), dsum);
  const auto& world = parallel::world();
  lo = world.min(lo);
  hi = world.max(hi);
  dsum = world.sum(dsum);
}

/// Mass of the plate's grains (group 2).
template <class ExecSpace, class Particles, class Groups>
double plate_grain_mass(const Particles& p, const Groups& group) {
  double mass = 0;
  Kokkos::parallel_reduce(
      "shoal::sim::plate_mass", Kokkos::RangePolicy<ExecSpace>(0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& m) { m += group(i) == 2 ? p.mass(i) : 0.0; }, mass);
  return parallel::world().sum(mass);
}

/// Lowest centre of the plate's grains along axis g (where its backing plane lies).
template <class ExecSpace, class Particles, class Groups>
double plate_lowest_centre(const Particles& p, const Groups& group, int g) {
  const auto x = p.x;
  double lowest = 1e300;
  Kokkos::parallel_reduce(
      "shoal::sim::plate_backing", Kokkos::RangePolicy<ExecSpace>(0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& m) {
        if (group(i) == 2 && x(i, g) < m) m = x(i, g);
      },
      Kokkos::Min<double>(lowest));
  return parallel::world().min(lowest);
}
}  // namespace

template <class ExecSpace>
ShearCell<ExecSpace>::ShearCell(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, bool restart)
    : spec_(scene.shear_cell),
      density_(scene.particles.material.density),
      grainer_(slab_settings(scene)) {
  viscosity_ = grainer_.settings().fluid_viscosity;  // the [fluid]'s or the affine liquid's
  const int g = spec_.gradient_axis;
  const int f = spec_.flow_axis, v = 3 - f - g;
  area_ = (scene.hi[std::size_t(f)] - scene.lo[std::size_t(f)]) * (scene.hi[std::size_t(v)] - scene.lo[std::size_t(v)]);
  auto& p = dem.particles();
  double lo = 1e300, hi = -1e300, dsum = 0;
  layer_extent<ExecSpace>(p, g, lo, hi, dsum);
  const std::int64_t grains = parallel::world().sum(static_cast<std::int64_t>(p.n));
  mean_diameter_ = grains ? dsum / double(grains) : 0.0;
  if (!restart) {
    wall_grains_ = dem.assign_groups(g, lo + spec_.wall_thickness, hi - spec_.wall_thickness);
    if (wall_grains_[0] == 0 || wall_grains_[1] == 0)
      throw std::runtime_error("shoal: shear_cell.wall_thickness leaves a wall without grains");
  }
  plate_.mass = plate_grain_mass<ExecSpace>(p, dem.groups()) * spec_.plate_mass_factor;
  if (!restart) {  // a restart's plate state comes with restore()
    plate_.backing = plate_lowest_centre<ExecSpace>(p, dem.groups(), g);
    auto& motion = dem.group_motion();
    motion.backing = true;
    motion.axis = g;
    motion.backing_at = plate_.backing;
  }
  dem.set_group_drive([this](const std::array<double, 3>& force, double dt, dem::GroupMotion& motion) {
    servo(force, dt, motion);
  });
  affine_ = spec_.affine_fluid_viscosity > 0;
  if (affine_) {
    // Zero drag and fluid velocity until the drive starts (set_affine_fluid): the compression
    // stage packs the layer dry, as a drained rheometer's layer is packed before it shears.
    dem.enable_hydrodynamics(false, 0.0);
  }
}

template <class ExecSpace>
void ShearCell<ExecSpace>::servo(const std::array<double, 3>& force, double dt, dem::GroupMotion& motion) {
  // The plate's position moves with the velocity of the step just taken; then M dV/dt = F - P A
  // along the gradient axis, the pressure pushing the plate towards the assembly (the plate
  // lies on the +axis side).
  plate_.force = force;
  const int a = spec_.gradient_axis;
  plate_.position += dt * motion.velocity[a];
  if (plate_.mass > 0) motion.velocity[a] += dt * (force[std::size_t(a)] - spec_.pressure * area_) / plate_.mass;
  motion.backing_at = plate_.backing + plate_.position;
}

template <class ExecSpace>
void ShearCell<ExecSpace>::set_affine_fluid(dem::DemSystem<ExecSpace>& dem, double bottom, double top) {
  // Stokes drag 3 pi mu_f d on the free grains (semi-implicit in the DEM kick; the walls' grains move
  // kinematically), towards the affine profile.
  auto& p = dem.particles();
  const auto x = p.x;
  const auto r = p.radius;
  const auto group = dem.groups();
  const auto u = dem.hydrodynamics().fluid_velocity;
  const auto drag = dem.hydrodynamics().drag;
  const int f = spec_.flow_axis, g = spec_.gradient_axis;
  const double speed = driving_ ? speed_ : 0.0, span = std::max(top - bottom, 1e-300);
  const double mu = spec_.affine_fluid_viscosity;
  Kokkos::parallel_for(
      "shoal::sim::affine_fluid", Kokkos::RangePolicy<ExecSpace>(0, int(p.n)), KOKKOS_LAMBDA(int i) {
        double s = (x(i, g) - bottom) / span;
        s = s < 0 ? 0.0 : (s > 1 ? 1.0 : s);
        u(i, f) = speed * s;
        drag(i) = group(i) == 0 ? 6.0 * shoal::pi * mu * r(i) : 0.0;
      });
  affine_set_ = true;
}

template <class ExecSpace>
double ShearCell<ExecSpace>::gap(dem::DemSystem<ExecSpace>& dem, double& bottom_top, double& plate_bottom) {
  auto& p = dem.particles();
  const auto x = p.x;
  const auto r = p.radius;
  const auto group = dem.groups();
  const int g = spec_.gradient_axis;
  double fixed_sum = 0, plate_sum = 0, fixed_n = 0, plate_n = 0, top_of_fixed = -1e300, bottom_of_plate = 1e300;
  Kokkos::parallel_reduce(
      "shoal::sim::shear_cell_gap", Kokkos::RangePolicy<ExecSpace>(0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& fs, double& ps, double& fn, double& pn, double& tf, double& bp) {
        if (group(i) == 1) {
          fs += x(i, g);
          fn += 1;
          if (x(i, g) + r(i) > tf) tf = x(i, g) + r(i);
        } else if (group(i) == 2) {
          ps += x(i, g);
          pn += 1;
          if (x(i, g) - r(i) < bp) bp = x(i, g) - r(i);
        }
      },
      fixed_sum, plate_sum, fixed_n, plate_n, Kokkos::Max<double>(top_of_fixed), Kokkos::Min<double>(bottom_of_plate));
  // Global: the drive speed and the strain are the same decision on every process.
  const auto& world = parallel::world();
  double sums[4] = {fixed_sum, plate_sum, fixed_n, plate_n};
  world.sum(sums, 4);
  bottom_top = world.max(top_of_fixed);
  plate_bottom = world.min(bottom_of_plate);
  return sums[1] / std::max(sums[3], 1.0) - sums[0] / std::max(sums[2], 1.0);
}

template <class ExecSpace>
void ShearCell<ExecSpace>::before_step(Sim& sim) {
  auto& dem = sim.dem();
  if (affine_ && driving_ && !affine_set_) {  // a restart: the profile was not in the checkpoint
    double a, b;
    gap(dem, a, b);
    set_affine_fluid(dem, a, b);
  }
  if (driving_ || dem.time() < spec_.compress_time) return;
  double a, b;
  gap_at_start_ = gap(dem, a, b);
  const double sqrt_p = std::sqrt(spec_.pressure / density_);
  speed_ = spec_.inertial_number > 0 ? spec_.inertial_number * gap_at_start_ * sqrt_p / mean_diameter_
                                     : spec_.viscous_number * gap_at_start_ * spec_.pressure / viscosity_;
  dem.group_motion().velocity[spec_.flow_axis] = speed_;
  drive_start_ = dem.time();
  last_time_ = dem.time();
  driving_ = true;
  if (affine_) set_affine_fluid(dem, a, b);
}

template <class ExecSpace>
void ShearCell<ExecSpace>::after_log(Sim& sim, const LogRow&) {
  auto& dem = sim.dem();
  if (!driving_) return;
  double bottom_top, plate_bottom;
  const double h = gap(dem, bottom_top, plate_bottom);
  strain_ += speed_ * (dem.time() - last_time_) / std::max(h, 1e-300);
  last_time_ = dem.time();
  if (affine_) set_affine_fluid(dem, bottom_top, plate_bottom);
  if (strain_ < spec_.steady_strain) return;
  const auto stress = analysis::grain_stress(dem);
  auto& p = dem.particles();
  grainer_.compute(p.x, p.v, p.radius, stress, p.mass_per_cubed_radius);
  // Core: slabs whose centres lie at least core_margin from both walls' grain surfaces.
  const auto centres = grainer_.bin_centres();
  const auto g = std::size_t(spec_.gradient_axis);
  double n = 0, si = 0, siv = 0, smu = 0, sphi = 0, sp = 0, srate = 0, splane = 0;
  // sigma_fg / sigma_gg: the friction on the shear plane, comparable with the plate's F_f/F_g.
  const int f = spec_.flow_axis, gg = spec_.gradient_axis;
  const int fg_component = (f + gg == 1) ? analysis::kSxy : ((f + gg == 2) ? analysis::kSxz : analysis::kSyz);
  const int gg_component = analysis::kSxx + gg;
  for (int b = 0; b < grainer_.bin_count(); ++b) {
    const double y = centres[std::size_t(b)][g];
    if (y < bottom_top + spec_.core_margin || y > plate_bottom - spec_.core_margin) continue;
    const double mu = grainer_.value(b, analysis::kFriction), I = grainer_.value(b, analysis::kInertial);
    if (!std::isfinite(mu) || !std::isfinite(I)) continue;
    n += 1;
    si += I;
    smu += mu;
    sphi += grainer_.value(b, analysis::kPhi);
    sp += grainer_.value(b, analysis::kPressure);
    srate += grainer_.value(b, analysis::kDeviatoricRate);
    splane += std::fabs(grainer_.value(b, fg_component)) / grainer_.value(b, gg_component);
    if (viscosity_ > 0) siv += grainer_.value(b, analysis::kViscous);
  }
  if (n == 0) return;
  const double normal = plate_.force[std::size_t(spec_.gradient_axis)];
  n_ += 1;
  sum_i_ += si / n;
  sum_i2_ += (si / n) * (si / n);
  sum_iv_ += siv / n;
  sum_mu_ += smu / n;
  sum_mu2_ += (smu / n) * (smu / n);
  sum_phi_ += sphi / n;
  sum_p_ += sp / n;
  sum_rate_ += srate / n;
  sum_plane_ += splane / n;
  sum_mu_wall_ += normal > 0 ? std::fabs(plate_.force[std::size_t(spec_.flow_axis)]) / normal : 0.0;
}

template <class ExecSpace>
nlohmann::json ShearCell<ExecSpace>::summary() const {
  nlohmann::json j;
  const double k = n_ > 0 ? 1.0 / n_ : 0.0;
  j["imposed_pressure_Pa"] = spec_.pressure;
  j["imposed_inertial_number"] = spec_.inertial_number;
  j["imposed_viscous_number"] = spec_.viscous_number;
  if (affine_) j["affine_fluid_viscosity_Pa_s"] = spec_.affine_fluid_viscosity;
  j["wall_speed_m_per_s"] = speed_;
  j["gap_at_start_m"] = gap_at_start_;
  j["mean_diameter_m"] = mean_diameter_;
  j["shear_strain"] = strain_;
  j["steady_samples"] = n_;
  j["fixed_wall_grains"] = wall_grains_[0];
  j["plate_grains"] = wall_grains_[1];
  if (n_ > 0) {
    j["inertial_number"] = sum_i_ * k;
    j["inertial_number_std"] = std::sqrt(std::max(0.0, sum_i2_ * k - sum_i_ * sum_i_ * k * k));
    j["friction_mu"] = sum_mu_ * k;
    j["friction_mu_std"] = std::sqrt(std::max(0.0, sum_mu2_ * k - sum_mu_ * sum_mu_ * k * k));
    j["friction_mu_wall"] = sum_mu_wall_ * k;
    j["friction_shear_plane"] = sum_plane_ * k;
    j["packing_fraction"] = sum_phi_ * k;
    j["core_pressure_Pa"] = sum_p_ * k;
    j["core_shear_rate_per_s"] = sum_rate_ * k;
    if (viscosity_ > 0) j["viscous_number"] = sum_iv_ * k;
  }
  j["definition"] =
      "averages over log rows from shear_strain >= steady_strain, each over the core slabs (centres at least "
      "core_margin from both walls' grains); friction_mu = tau/P of the coarse-grained contact stress "
      "(tau = sqrt(s:s/2)); friction_shear_plane = |sigma_fg|/sigma_gg in the core; friction_mu_wall = "
      "|F_flow|/F_gradient on the top plate (equal to friction_shear_plane in steady shear)";
  return j;
}

template <class ExecSpace>
void ShearCell<ExecSpace>::save(io::Checkpoint& c) const {
  c.reals["shear_cell.state"] = {driving_ ? 1.0 : 0.0, speed_, drive_start_, gap_at_start_, strain_, last_time_,
                                 n_, sum_i_, sum_iv_, sum_mu_, sum_phi_, sum_p_, sum_mu_wall_, sum_rate_, sum_mu2_,
                                 sum_i2_, double(wall_grains_[0]), double(wall_grains_[1]), sum_plane_};
  c.reals["shear_cell.plate"] = {plate_.position, plate_.force[0], plate_.force[1], plate_.force[2], plate_.backing};
}

template <class ExecSpace>
void ShearCell<ExecSpace>::restore(const io::Checkpoint& c, Sim&) {
  const auto& s = c.array("shear_cell.state");
  if (s.size() != 19) throw std::runtime_error("shoal::io: shear_cell.state has the wrong size");
  driving_ = s[0] > 0.5;
  speed_ = s[1];
  drive_start_ = s[2];
  gap_at_start_ = s[3];
  strain_ = s[4];
  last_time_ = s[5];
  n_ = s[6];
  sum_i_ = s[7];
  sum_iv_ = s[8];
  sum_mu_ = s[9];
  sum_phi_ = s[10];
  sum_p_ = s[11];
  sum_mu_wall_ = s[12];
  sum_rate_ = s[13];
  sum_mu2_ = s[14];
  sum_i2_ = s[15];
  wall_grains_ = {std::size_t(s[16]), std::size_t(s[17])};
  sum_plane_ = s[18];
  const auto& pl = c.array("shear_cell.plate");
  if (pl.size() != 5) throw std::runtime_error("shoal::io: shear_cell.plate has the wrong size");
  plate_.position = pl[0];
  plate_.force = {pl[1], pl[2], pl[3]};
  plate_.backing = pl[4];
}

template <class ExecSpace>
void ShearCell<ExecSpace>::summary(nlohmann::json& j, Sim&) {
  const nlohmann::json sc = summary();
  j["shear_cell"] = sc;
  for (const char* key : {"inertial_number", "viscous_number", "friction_mu", "packing_fraction"})
    if (sc.contains(key)) j[key] = sc[key];
}

#define SHOAL_INSTANTIATE_SHEAR_CELL(SPACE) template class ShearCell<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_SHEAR_CELL)

}  // namespace shoal::sim
