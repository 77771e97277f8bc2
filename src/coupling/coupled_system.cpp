#include "coupling/coupled_system.hpp"

#include <Kokkos_ScatterView.hpp>
#include <Kokkos_Timer.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::coupling {

namespace {
fluid::Limiter limiter_from(const std::string& name) {
  if (name == "minmod") return fluid::Limiter::minmod;
  if (name == "monotonized_central") return fluid::Limiter::monotonized_central;
  if (name == "none") return fluid::Limiter::none;
  if (name == "first_order") return fluid::Limiter::first_order;
  return fluid::Limiter::van_leer;
}
constexpr int G = cfd::ghost;
}  // namespace

cfd::Grid fluid_grid(const core::Scene& scene) {
  cfd::Grid g;
  for (int a = 0; a < 3; ++a) {
    g.n[a] = scene.fluid.cells[a];
    g.lo[a] = scene.lo[a];
    g.h[a] = (scene.hi[a] - scene.lo[a]) / g.n[a];
  }
  for (int f = 0; f < 6; ++f) {
    g.bc[f].kind = cfd::parse_face_kind(scene.fluid.faces[f].kind);
    g.bc[f].velocity = scene.fluid.faces[f].velocity;
  }
  return g;
}

cfd::FluidSettings fluid_settings(const core::Scene& scene) {
  const auto& f = scene.fluid;
  cfd::FluidSettings s;
  s.density = f.density;
  s.viscosity = f.viscosity;
  s.gravity = scene.gravity;
  s.body_acceleration = f.body_acceleration;
  s.limiter = limiter_from(f.limiter);
  s.cfl = f.cfl;
  s.viscous_number = f.viscous_number;
  if (f.max_dt > 0) s.max_dt = f.max_dt;
  s.poisson.tolerance = f.pressure_tolerance;
  s.poisson.max_iterations = f.pressure_max_iterations;
  s.poisson.multigrid = f.pressure_solver != "jacobi";
  s.poisson.backend = f.pressure_solver == "hypre_pfmg"  ? cfd::PoissonBackend::hypre_pfmg
                      : f.pressure_solver == "hypre_smg" ? cfd::PoissonBackend::hypre_smg
                                                         : cfd::PoissonBackend::multigrid;
  return s;
}

CouplingSettings coupling_settings(const core::Scene& scene) {
  const auto& c = scene.coupling;
  CouplingSettings s;
  const std::string& law = c.drag_law;
  s.law.law = law == "wen_yu"      ? drag::Law::wen_yu
              : law == "gidaspow"  ? drag::Law::gidaspow
              : law == "di_felice" ? drag::Law::di_felice
              : law == "bvk"       ? drag::Law::bvk
              : law == "stokes"    ? drag::Law::stokes
                                   : drag::Law::syamlal_obrien;
  s.kernel_width = c.kernel_width;
  s.min_fluid_fraction = c.min_fluid_fraction;
  s.two_way = c.two_way;
  return s;
}

template <class ExecSpace>
CoupledSystem<ExecSpace>::CoupledSystem(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, ExecSpace space)
    : space_(space), scene_(scene), dem_(dem) {
  fluid_ = std::make_unique<Fluid>(space_, fluid_grid(scene), fluid_settings(scene));
  coupler_ = std::make_unique<Coupler<ExecSpace>>(space_, *fluid_, coupling_settings(scene));
  dem_.enable_hydrodynamics(scene.coupling.drag_update == "explicit", scene.fluid.density);
  auto& hy = dem_.hydrodynamics();
  coupler_->deposit_volume(dem_.particles(), *fluid_);
  Kokkos::deep_copy(space_, fluid_->volume_fraction(), fluid_->volume_fraction_next());
  fluid_->fill_ghosts();
  coupler_->particle_forces(dem_.particles(), *fluid_, hy.force, hy.fluid_velocity, hy.drag, hy.fluid_fraction);
  dem_.compute_forces(false);  // the first kick sees buoyancy and the pressure force
}

double LubricationStats::percentile_log10_x(double q) const {
  if (samples <= 0) return lo;
  const double target = q * samples;
  double seen = 0;
  const double width = (hi - lo) / bins;
  for (int b = 0; b < bins; ++b) {
    seen += histogram[std::size_t(b)];
    if (seen >= target) return lo + (b + 1) * width;  // upper edge of the bin: never optimistic
  }
  return hi;
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::sample_lubrication() {
  if (lubrication_.terminal_velocity <= 0) {
    // The mean grain (a packing file leaves scene.particles.diameter unset).
    const auto radius = dem_.particles().radius;
    double sum = 0;
    const int n = static_cast<int>(dem_.size());  // the owned rows (a distributed run's ghosts follow)
    Kokkos::parallel_reduce(
        "shoal::coupling::mean_radius", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
        KOKKOS_LAMBDA(int i, double& acc) { acc += radius(i); }, sum);
    double totals[2] = {sum, double(n)};
    parallel::world().sum(totals, 2);
    if (totals[1] == 0) return;
    const double d = 2 * totals[0] / totals[1];
    lubrication_.terminal_velocity =
        drag::terminal_velocity(coupler_->settings().law, 1.0, d, scene_.particles.material.density,
                                scene_.fluid.density, scene_.fluid.viscosity,
                                std::sqrt(scene_.gravity[0] * scene_.gravity[0] + scene_.gravity[1] * scene_.gravity[1] +
                                          scene_.gravity[2] * scene_.gravity[2]));
  }
  const double ut = lubrication_.terminal_velocity;
  if (!(ut > 0)) return;
  auto& grains = dem_.particles();
  auto& hy = dem_.hydrodynamics();
  const auto v = grains.v;
  const auto uf = hy.fluid_velocity;
  const auto eps = hy.fluid_fraction;
  using memory_space = typename ExecSpace::memory_space;
  constexpr int bins = LubricationStats::bins;
  const double lo = LubricationStats::lo, scale = bins / (LubricationStats::hi - LubricationStats::lo);
  Kokkos::View<double*, memory_space> hist("shoal::coupling::lubrication_histogram", bins);
  auto scatter = Kokkos::Experimental::create_scatter_view(hist);
  double max_x = -1e300, max_y = -1e300, significant = 0;
  Kokkos::parallel_reduce(
      "shoal::coupling::lubrication", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(grains.n)),
      KOKKOS_LAMBDA(int i, double& mx, double& my, double& sig) {
        double rel2 = 0, f2 = 0;
        for (int c = 0; c < 3; ++c) {
          const double r = uf(i, c) - v(i, c);
          rel2 += r * r;
          f2 += uf(i, c) * uf(i, c);
        }
        const double lx = log10(sqrt(rel2) / ut + 1e-300);
        const double alpha = pow(eps(i), 4.14);
        const double ly = log10(sqrt(f2) / (2 * alpha * ut) + 1e-300);
        if (lx > mx) mx = lx;
        if (ly > my) my = ly;
        if (lx > 0 && ly > 0 && lx / ly > 1) sig += 1;
        int b = static_cast<int>(floor((lx - lo) * scale));
        b = b < 0 ? 0 : (b >= bins ? bins - 1 : b);
        auto acc = scatter.access();
        acc(b) += 1.0;
      },
      Kokkos::Max<double>(max_x), Kokkos::Max<double>(max_y), significant);
  Kokkos::Experimental::contribute(hist, scatter);
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), hist);
  // Over every process's grains: the histogram with the counts, then the maxima.
  std::vector<double> sums(h.data(), h.data() + bins);
  sums.push_back(significant);
  sums.push_back(double(grains.n));
  const auto& comm = parallel::world();
  comm.sum(sums.data(), static_cast<int>(sums.size()));
  double maxima[2] = {max_x, max_y};
  comm.max(maxima, 2);
  for (int b = 0; b < bins; ++b) lubrication_.histogram[std::size_t(b)] += sums[std::size_t(b)];
  lubrication_.max_log10_x = std::max(lubrication_.max_log10_x, maxima[0]);
  lubrication_.max_log10_y = std::max(lubrication_.max_log10_y, maxima[1]);
  lubrication_.significant += sums[std::size_t(bins)];
  lubrication_.samples += sums[std::size_t(bins) + 1];
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::save_state(io::Checkpoint& c) const {
  fluid_->save_state(c);
  c.set_int("coupled.steps_to_fluid", steps_to_fluid_);
  c.ints["coupled.counts"] = {stats_.fluid_steps, stats_.dem_substeps, stats_.pressure_iterations,
                              stats_.particle_limited_steps, stats_.relaxation_limited_steps};
  c.reals["coupled.stats"] = {stats_.fluid_s, stats_.coupling_s, stats_.max_continuity, stats_.last_fluid_dt,
                              stats_.momentum_returned[0], stats_.momentum_returned[1], stats_.momentum_returned[2]};
  c.reals["coupled.lubrication_histogram"] = lubrication_.histogram;
  c.reals["coupled.lubrication"] = {lubrication_.max_log10_x, lubrication_.max_log10_y, lubrication_.samples,
                                    lubrication_.significant, lubrication_.terminal_velocity};
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::restore_state(const io::Checkpoint& c) {
  fluid_->restore_state(c);
  steps_to_fluid_ = c.integer("coupled.steps_to_fluid");
  const auto& k = c.int_array("coupled.counts");
  stats_.fluid_steps = k.at(0);
  stats_.dem_substeps = k.at(1);
  stats_.pressure_iterations = k.at(2);
  stats_.particle_limited_steps = k.at(3);
  stats_.relaxation_limited_steps = k.at(4);
  const auto& r = c.array("coupled.stats");
  stats_.fluid_s = r.at(0);
  stats_.coupling_s = r.at(1);
  stats_.max_continuity = r.at(2);
  stats_.last_fluid_dt = r.at(3);
  stats_.momentum_returned = {r.at(4), r.at(5), r.at(6)};
  lubrication_.histogram = c.array("coupled.lubrication_histogram");
  lubrication_.histogram.resize(LubricationStats::bins, 0.0);
  const auto& l = c.array("coupled.lubrication");
  lubrication_.max_log10_x = l.at(0);
  lubrication_.max_log10_y = l.at(1);
  lubrication_.samples = l.at(2);
  lubrication_.significant = l.at(3);
  lubrication_.terminal_velocity = l.at(4);
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::close_exchange() {
  if (!scene_.coupling.conserve_momentum || !scene_.coupling.two_way || scene_.particles.fixed) return;
  auto& grains = dem_.particles();  // synchronised: the deferred half kick is in the impulses
  const auto taken = coupler_->conserve_momentum(grains, dem_.hydrodynamics().impulse, *fluid_);
  for (int d = 0; d < 3; ++d) stats_.momentum_returned[std::size_t(d)] += taken[std::size_t(d)];
}

template <class ExecSpace>
std::array<double, 3> CoupledSystem<ExecSpace>::total_momentum() {
  close_exchange();
  const auto& grains = dem_.particles();
  double g[3] = {0, 0, 0};
  Kokkos::parallel_reduce(
      "shoal::coupling::grain_momentum", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(grains.n)),
      KOKKOS_LAMBDA(int i, double& a, double& b, double& c) {
        const double m = grains.mass(i);
        a += m * grains.v(i, 0);
        b += m * grains.v(i, 1);
        c += m * grains.v(i, 2);
      },
      g[0], g[1], g[2]);
  parallel::world().sum(g, 3);  // every process's grains (the fluid is every process's whole)
  std::array<double, 3> m = fluid_momentum();
  for (std::size_t d = 0; d < 3; ++d) m[d] += g[d];
  return m;
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::fluid_step(std::int64_t steps_left) {
  Kokkos::Timer t;
  close_exchange();
  const double dt = scene_.time.dt;
  double dt_fluid = fluid_->stable_dt();
  if (scene_.coupling.fluid_dt > 0) dt_fluid = std::min(dt_fluid, scene_.coupling.fluid_dt);
  // The grains may not outrun the frozen fields: within one fluid step the fastest grain,
  // speeding up under gravity, moves at most particle_cfl cells (v t + g t^2 / 2 = c h).
  {
    const cfd::Grid& g = fluid_->grid();
    const double h = std::min({g.h[0], g.h[1], g.h[2]}) * scene_.coupling.particle_cfl;
    const double v = dem_.max_speed();
    const double a = std::sqrt(scene_.gravity[0] * scene_.gravity[0] + scene_.gravity[1] * scene_.gravity[1] +
                               scene_.gravity[2] * scene_.gravity[2]);
    const double limit = a > 0 ? (std::sqrt(v * v + 2 * a * h) - v) / a : (v > 0 ? h / v : dt_fluid);
    if (limit < dt_fluid) {
      dt_fluid = limit;
      ++stats_.particle_limited_steps;
    }
  }
  // Two-way coupling is partitioned (each phase sees the other frozen over the step); in a
  // dense suspension the pressure-drag feedback through continuity then grows unless the
  // step stays below a fraction of the shortest particle relaxation time m / (DgA V).
  if (scene_.coupling.two_way) {
    const double limit = scene_.coupling.relaxation_cfl * dem_.min_relaxation_time();
    if (limit < dt_fluid) {
      dt_fluid = limit;
      ++stats_.relaxation_limited_steps;
    }
  }
  const std::int64_t sub = std::max<std::int64_t>(
      1, std::min<std::int64_t>(steps_left, std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(dt_fluid / dt)),
                                                                     1, scene_.coupling.max_subcycles)));
  auto& hy = dem_.hydrodynamics();
  const auto& grains = dem_.particles();
  // eps from where the grains are now: the fluid's d(eps)/dt is the change over the last
  // step (one step behind). Extrapolating to x + dt v instead turns the contact vibration
  // of a packed bed (velocities oscillating at the contact frequency, displacements tiny)
  // into large spurious volume sources once the fluid step spans several contact times.
  coupler_->deposit_volume(grains, *fluid_);
  // That change happened over the last fluid step; a step of another length (the last one of
  // a run, an adaptive change) takes it at the same rate, not as a spike.
  const double dt_step = static_cast<double>(sub) * dt;
  if (stats_.last_fluid_dt > 0 && std::fabs(dt_step - stats_.last_fluid_dt) > 1e-12 * dt_step)
    fluid_->set_volume_fraction_rate_factor(dt_step / stats_.last_fluid_dt);
  coupler_->deposit_drag(grains, hy.drag, *fluid_);
  shoal::fence(space_, "shoal::coupling::deposit");
  stats_.coupling_s += t.seconds();
  t.reset();
  const cfd::FluidStepInfo info = fluid_->step(static_cast<double>(sub) * dt);
  shoal::fence(space_, "shoal::coupling::fluid_step");
  stats_.pressure_iterations += info.pressure_iterations;
  stats_.max_continuity = std::max(stats_.max_continuity, info.continuity_residual);
  stats_.last_fluid_dt = info.dt;
  stats_.fluid_s += t.seconds();
  t.reset();
  if (previous_force_.extent(0) != hy.force.extent(0))
    previous_force_ = Kokkos::View<double* [3], typename ExecSpace::memory_space>("shoal::coupling::previous_force",
                                                                                  hy.force.extent(0));
  Kokkos::deep_copy(space_, previous_force_, hy.force);
  coupler_->particle_forces(grains, *fluid_, hy.force, hy.fluid_velocity, hy.drag, hy.fluid_fraction);
  // The grains' next kick reads the force of the last evaluation: bring the new pressure force
  // into it, so that the impulse bookkeeping and the kick see the same hydrodynamic force.
  if (!scene_.particles.fixed) dem_.hydro_force_changed(previous_force_);
  shoal::fence(space_, "shoal::coupling::particle_forces");
  stats_.coupling_s += t.seconds();
  steps_to_fluid_ = sub;
  stats_.dem_substeps += sub;
  ++stats_.fluid_steps;
}

template <class ExecSpace>
void CoupledSystem<ExecSpace>::step(std::int64_t steps_left) {
  if (steps_to_fluid_ == 0) fluid_step(steps_left);
  --steps_to_fluid_;
  dem_.step();
}

namespace {
/// One grid axis as sample() interpolates along it (a namespace-scope type: CUDA device
/// lambdas may not capture function-local types).
struct SampleAxis {
  double lo, h;
  int n;
  bool periodic;
};
}  // namespace

template <class ExecSpace>
std::vector<ProbeSample> CoupledSystem<ExecSpace>::sample(const std::vector<std::array<double, 3>>& points) const {
  const int np = static_cast<int>(points.size());
  std::vector<ProbeSample> out(points.size());
  if (np == 0) return out;
  using memory_space = typename ExecSpace::memory_space;
  Kokkos::View<double* [3], memory_space> where("shoal::coupling::probe_points", np);
  constexpr int nv = 16;  // p', eps, u (3), beta, beta v (3), -, grad p' (3), eps u (3)
  Kokkos::View<double* [nv], memory_space> values("shoal::coupling::probe_values", np);
  auto hw = Kokkos::create_mirror_view(where);
  for (int i = 0; i < np; ++i)
    for (int a = 0; a < 3; ++a) hw(i, a) = points[std::size_t(i)][std::size_t(a)];
  Kokkos::deep_copy(space_, where, hw);
  const cfd::Grid& g = fluid_->grid();
  const SampleAxis ax[3] = {{g.lo[0], g.h[0], g.n[0], g.periodic(0)},
                      {g.lo[1], g.h[1], g.n[1], g.periodic(1)},
                      {g.lo[2], g.h[2], g.n[2], g.periodic(2)}};
  const SampleAxis a0 = ax[0], a1 = ax[1], a2 = ax[2];
  const auto pr = fluid_->dynamic_pressure(), eps = fluid_->volume_fraction();
  const auto u = fluid_->velocity(0), v = fluid_->velocity(1), w = fluid_->velocity(2);
  const auto beta = coupler_->drag_per_volume(), bv0 = coupler_->drag_velocity(0), bv1 = coupler_->drag_velocity(1),
             bv2 = coupler_->drag_velocity(2);
  Kokkos::parallel_for(
      "shoal::coupling::sample", Kokkos::RangePolicy<ExecSpace>(space_, 0, np), KOKKOS_LAMBDA(int p) {
        // Two cell centres and a weight per axis (clamped at walls, wrapped on periodic axes).
        int lo[3], hi[3];
        double t[3];
        for (int d = 0; d < 3; ++d) {
          const SampleAxis a = d == 0 ? a0 : (d == 1 ? a1 : a2);
          const double s = (where(p, d) - a.lo) / a.h - 0.5;
          int i0 = static_cast<int>(floor(s));
          double f = s - i0;
          int i1 = i0 + 1;
          if (a.periodic) {
            i0 = ((i0 % a.n) + a.n) % a.n;
            i1 = ((i1 % a.n) + a.n) % a.n;
          } else {
            if (i0 < 0) { i0 = 0; f = 0; }
            if (i1 > a.n - 1) { i1 = a.n - 1; if (i0 > a.n - 1) i0 = a.n - 1; f = i0 == i1 ? 0 : f; }
            if (i1 < 0) i1 = 0;
          }
          lo[d] = i0;
          hi[d] = i1;
          t[d] = f;
        }
        double acc[nv] = {};
        const double inv_h[3] = {1 / a0.h, 1 / a1.h, 1 / a2.h};
        for (int c = 0; c < 8; ++c) {
          const int I = (c & 1) ? hi[0] : lo[0], J = (c & 2) ? hi[1] : lo[1], K = (c & 4) ? hi[2] : lo[2];
          double wd[3], dwd[3];  // weight and its derivative along each axis
          for (int d = 0; d < 3; ++d) {
            const bool up = (c >> d) & 1;
            wd[d] = up ? t[d] : 1 - t[d];
            dwd[d] = (lo[d] == hi[d] ? 0.0 : (up ? 1.0 : -1.0)) * inv_h[d];  // clamped: no gradient
          }
          const double wt = wd[0] * wd[1] * wd[2];
          const double pc = pr(I, J, K);
          acc[10] += dwd[0] * wd[1] * wd[2] * pc;
          acc[11] += wd[0] * dwd[1] * wd[2] * pc;
          acc[12] += wd[0] * wd[1] * dwd[2] * pc;
          if (wt == 0) continue;
          const int gi = I + G, gj = J + G, gk = K + G;
          acc[0] += wt * pc;
          acc[1] += wt * eps(gi, gj, gk);
          acc[2] += wt * 0.5 * (u(gi, gj, gk) + u(gi + 1, gj, gk));
          acc[3] += wt * 0.5 * (v(gi, gj, gk) + v(gi, gj + 1, gk));
          acc[4] += wt * 0.5 * (w(gi, gj, gk) + w(gi, gj, gk + 1));
          // Superficial velocity eps u from the faces' fluxes (eps on a face: the mean of its
          // cells), the quantity continuity holds exactly.
          const double ec = eps(gi, gj, gk);
          acc[13] += wt * 0.25 * ((ec + eps(gi - 1, gj, gk)) * u(gi, gj, gk) + (ec + eps(gi + 1, gj, gk)) * u(gi + 1, gj, gk));
          acc[14] += wt * 0.25 * ((ec + eps(gi, gj - 1, gk)) * v(gi, gj, gk) + (ec + eps(gi, gj + 1, gk)) * v(gi, gj + 1, gk));
          acc[15] += wt * 0.25 * ((ec + eps(gi, gj, gk - 1)) * w(gi, gj, gk) + (ec + eps(gi, gj, gk + 1)) * w(gi, gj, gk + 1));
          acc[5] += wt * beta(I, J, K);
          acc[6] += wt * bv0(I, J, K);
          acc[7] += wt * bv1(I, J, K);
          acc[8] += wt * bv2(I, J, K);
        }
        for (int k = 0; k < nv; ++k) values(p, k) = acc[k];
      });
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), values);
  // Total pressure with the fluid-only path's reference: p = 0 at the domain's top along -g.
  const auto& gr = fluid_->settings().gravity;
  double top = 0;
  for (int a = 0; a < 3; ++a) top += gr[a] * (gr[a] < 0 ? g.lo[a] + g.n[a] * g.h[a] : g.lo[a]);
  const double rho = fluid_->settings().density, mu = fluid_->settings().viscosity;
  const double g_norm = std::sqrt(gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2]);
  for (int i = 0; i < np; ++i) {
    auto& s = out[std::size_t(i)];
    const auto& x = points[std::size_t(i)];
    s.excess_pressure = hv(i, 0);
    s.pressure = hv(i, 0) + rho * (gr[0] * x[0] + gr[1] * x[1] + gr[2] * x[2] - top);
    s.fluid_fraction = hv(i, 1);
    s.velocity = {hv(i, 2), hv(i, 3), hv(i, 4)};
    s.drag_per_volume = hv(i, 5);
    s.excess_pressure_gradient = {hv(i, 10), hv(i, 11), hv(i, 12)};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    s.permeability_darcy = s.permeability_drag = nan;
    if (s.drag_per_volume > 0) {
      double flux_dot_grad = 0, grad2 = 0;
      for (int a = 0; a < 3; ++a) {
        s.solid_velocity[std::size_t(a)] = hv(i, 6 + a) / s.drag_per_volume;
        const double q = hv(i, 13 + a) - s.fluid_fraction * s.solid_velocity[std::size_t(a)];
        flux_dot_grad += q * s.excess_pressure_gradient[std::size_t(a)];
        grad2 += s.excess_pressure_gradient[std::size_t(a)] * s.excess_pressure_gradient[std::size_t(a)];
      }
      const double floor = 1e-4 * rho * g_norm;  // ~1 Pa/m in water: slower seepage is noise
      if (grad2 > floor * floor) s.permeability_darcy = -mu * flux_dot_grad / grad2;
      s.permeability_drag = mu * s.fluid_fraction * s.fluid_fraction / s.drag_per_volume;
    }
  }
  return out;
}

template <class ExecSpace>
std::array<double, 3> CoupledSystem<ExecSpace>::fluid_momentum() const {
  const cfd::Grid& g = fluid_->grid();
  const auto eps = fluid_->volume_fraction();
  std::array<double, 3> m{};
  for (int d = 0; d < 3; ++d) {
    const auto vel = fluid_->velocity(d);
    // Faces of component d that carry a velocity: interior faces, and both boundary faces
    // on a periodic axis counted once (face n wraps to face 0).
    const int nf[3] = {g.n[0], g.n[1], g.n[2]};
    const bool periodic = g.periodic(d);
    double sum = 0;
    Kokkos::parallel_reduce(
        "shoal::coupling::fluid_momentum",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {nf[0], nf[1], nf[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
          const int c[3] = {i, j, k};
          if (c[d] == 0 && !periodic) return;  // a wall or inflow face: no fluid volume of its own
          int down[3] = {i + G, j + G, k + G};
          down[d] -= 1;  // ghost cells hold the wrap on a periodic axis
          const double e = 0.5 * (eps(i + G, j + G, k + G) + eps(down[0], down[1], down[2]));
          acc += e * vel(i + G, j + G, k + G);
        },
        sum);
    m[std::size_t(d)] = fluid_->settings().density * g.cell_volume() * sum;
  }
  return m;
}

#define SHOAL_INSTANTIATE_COUPLED(SPACE) template class CoupledSystem<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_COUPLED)

}  // namespace shoal::coupling
