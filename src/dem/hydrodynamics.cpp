// DemSystem's hydrodynamic hook: the per-grain fields the coupling fills (explicit force,
// fluid velocity, drag coefficient, impulse, fluid fraction) and what the run reads of them.
#include <cmath>
#include <limits>

#include "dem/dem_system.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {

template <class ExecSpace>
double DemSystem<ExecSpace>::min_relaxation_time() {
  if (!hydro_enabled_) return std::numeric_limits<double>::infinity();
  const auto p = particles_;
  const auto drag = hydro_.drag;
  double t = std::numeric_limits<double>::infinity();
  Kokkos::parallel_reduce(
      "shoal::dem::min_relaxation_time", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i, double& m) {
        if (drag(i) > 0) {
          const double tau = p.mass(i) / drag(i);
          if (tau < m) m = tau;
        }
      },
      Kokkos::Min<double>(t));
  t = parallel::world().min(t);
  return t < std::numeric_limits<double>::max() ? t : std::numeric_limits<double>::infinity();
}

template <class ExecSpace>
void DemSystem<ExecSpace>::hydro_force_changed(const Kokkos::View<double* [3], memory_space>& previous) {
  if (hydro_explicit_) {  // the drag is inside f too: evaluate everything again
    compute_forces(false);
    return;
  }
  auto f = particles_.f;
  const auto now = hydro_.force;
  Kokkos::parallel_for(
      "shoal::dem::hydro_force_changed", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i) {
        for (int c = 0; c < 3; ++c) f(i, c) += now(i, c) - previous(i, c);
      });
}

template <class ExecSpace>
void DemSystem<ExecSpace>::enable_hydrodynamics(bool explicit_drag, double fluid_density) {
  hydro_explicit_ = explicit_drag;
  fluid_density_ = fluid_density;
  if (hydro_enabled_) return;
  const std::size_t n = local_size();  // a distributed run's ghost rows too (they migrate as rows)
  hydro_.force = Kokkos::View<double* [3], memory_space>("shoal::dem::hydro_force", n);
  hydro_.fluid_velocity = Kokkos::View<double* [3], memory_space>("shoal::dem::fluid_velocity_at_grain", n);
  hydro_.drag = Kokkos::View<double*, memory_space>("shoal::dem::drag_coefficient", n);
  hydro_.impulse = Kokkos::View<double* [3], memory_space>("shoal::dem::hydro_impulse", n);
  hydro_.fluid_fraction = Kokkos::View<double*, memory_space>("shoal::dem::fluid_fraction_at_grain", n);
  hydro_enabled_ = true;
}

template <class ExecSpace>
HydroDiagnostics DemSystem<ExecSpace>::hydro_diagnostics() {
  HydroDiagnostics d;
  if (!hydro_enabled_) return d;
  synchronize();
  auto p = particles_;
  auto hy = hydro_;
  const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
  const bool drag_in_f = hydro_explicit_;
  double sums[3] = {0, 0, 0}, maxima[3] = {0, 0, 0};
  Kokkos::parallel_reduce(
      "shoal::dem::hydro_diagnostics", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& s0, double& s1, double& s2, double& m0, double& m1, double& m2) {
        const double m = p.mass(i), g[3] = {g0, g1, g2};
        double drag2 = 0, pres2 = 0, rest2 = 0;
        for (int c = 0; c < 3; ++c) {
          const double dv = hy.drag(i) * (hy.fluid_velocity(i, c) - p.v(i, c));
          const double pf = hy.force(i, c);
          const double rest = p.f(i, c) - m * g[c] - pf - (drag_in_f ? dv : 0.0);
          drag2 += dv * dv;
          pres2 += pf * pf;
          rest2 += rest * rest;
        }
        const double a = sqrt(drag2), b = sqrt(pres2), c = sqrt(rest2);
        s0 += a;
        s1 += b;
        s2 += c;
        if (a > m0) m0 = a;
        if (b > m1) m1 = b;
        if (c > m2) m2 = c;
      },
      sums[0], sums[1], sums[2], Kokkos::Max<double>(maxima[0]), Kokkos::Max<double>(maxima[1]),
      Kokkos::Max<double>(maxima[2]));
  const auto& comm = parallel::world();
  double totals[4] = {sums[0], sums[1], sums[2], static_cast<double>(p.n)};
  comm.sum(totals, 4);
  comm.max(maxima, 3);
  for (int k = 0; k < 3; ++k) sums[k] = totals[k];
  const double n = totals[3];
  if (n == 0) return d;
  d.drag_mean = sums[0] / n;
  d.pressure_mean = sums[1] / n;
  d.contact_mean = sums[2] / n;
  d.drag_max = maxima[0];
  d.pressure_max = maxima[1];
  d.contact_max = maxima[2];
  return d;
}

template <class ExecSpace>
std::vector<double> DemSystem<ExecSpace>::drag_forces_host() {
  std::vector<double> out(3 * particles_.n, 0.0);
  if (!hydro_enabled_) return out;
  synchronize();
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.v);
  auto hu = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), hydro_.fluid_velocity);
  auto hb = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), hydro_.drag);
  for (std::size_t i = 0; i < particles_.n; ++i)
    for (std::size_t c = 0; c < 3; ++c) out[3 * i + c] = hb(i) * (hu(i, c) - hv(i, c));
  // Every process's rows on the first, in rank order: the order of to_host().
  if (distributed_) out = parallel::world().gather(out);
  return out;
}

#define SHOAL_INSTANTIATE_DEM_HYDRO(SPACE)                                                          \
  template double DemSystem<SPACE>::min_relaxation_time();                                          \
  template void DemSystem<SPACE>::hydro_force_changed(const Kokkos::View<double* [3], SPACE::memory_space>&); \
  template void DemSystem<SPACE>::enable_hydrodynamics(bool, double);                                \
  template HydroDiagnostics DemSystem<SPACE>::hydro_diagnostics();                                   \
  template std::vector<double> DemSystem<SPACE>::drag_forces_host();
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM_HYDRO)

}  // namespace shoal::dem
