// DemSystem's diagnostics: energies, coordination, overlaps and wall forces at log times.
#include <algorithm>
#include <cmath>

#include "dem/dem_system.hpp"
#include "kernels/kokkos_compat.hpp"
#include "dem/grain_access.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {

template <class ExecSpace>
Diagnostics DemSystem<ExecSpace>::diagnostics() {
  synchronize();
  Diagnostics d;
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
  auto offsets = list_.offsets;
  auto nbr = list_.neighbors;
  const Box box = box_;
  const contact::PairLaw law = grain_law_;
  const double pair_weight = list_.half ? 1.0 : 0.5;
  auto walls = walls_;
  const int nw = static_cast<int>(walls_.extent(0));
  const double time = time_;
  auto pair_energy = KOKKOS_LAMBDA(const contact::PairLaw& l, double delta, double r_eff) {
    double force, stiffness;
    l.normal_elastic(delta, r_eff, force, stiffness);
    // Hertz: U = (2/5) F delta; linear: U = (1/2) F delta.
    return (l.model == contact::Model::hertz_mindlin ? 0.4 : 0.5) * force * delta;
  };
  // One pass over the grains: kinetic and gravitational energies, the largest speed, the
  // pair contacts (count, elastic energy, largest overlap over the smaller radius) and the
  // walls' (elastic energy, largest overlap over the radius). Each sum adds the same terms in
  // the same order as a reduction of its own would.
  std::int64_t contacts = 0;
  double kinetic_t = 0, kinetic_r = 0, gravity = 0, max_speed2 = 0;
  double elastic = 0, max_ratio = 0, wall_elastic = 0, wall_ratio = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::diagnostics", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& kt, double& kr, double& pg, double& s2max, std::int64_t& count, double& energy,
                    double& ratio_max, double& wall_energy, double& wall_ratio_max) {
        const Vec3 xi = load(p.x, i), vi = load(p.v, i), wi = load(p.w, i);
        const double ri = p.radius(i);
        kt += 0.5 * p.mass(i) * (vi.x * vi.x + vi.y * vi.y + vi.z * vi.z);
        kr += 0.5 * p.inertia(i) * (wi.x * wi.x + wi.y * wi.y + wi.z * wi.z);
        pg -= p.mass(i) * (g0 * xi.x + g1 * xi.y + g2 * xi.z);
        const double s2 = vi.x * vi.x + vi.y * vi.y + vi.z * vi.z;
        if (s2 > s2max) s2max = s2;
        for (int k = offsets(i); k < offsets(i + 1); ++k) {
          const int j = neighbor_index(nbr(k));
          const double rj = p.radius(j);
          const Vec3 dx = box.separation(xi, load(p.x, j));
          const double delta = ri + rj - norm(dx);
          if (delta > 0) {
            ++count;
            energy += pair_weight * pair_energy(law, delta, ri * rj / (ri + rj));
          }
          const double ratio = delta / shoal::min(ri, rj);
          if (ratio > ratio_max) ratio_max = ratio;
        }
        for (int k = 0; k < nw; ++k) {
          Vec3 nrm;
          const double delta = walls(k).active(time) ? walls(k).overlap(xi, ri, time, nrm) : -1.0;
          if (delta > 0) wall_energy += pair_energy(walls(k).law, delta, ri);
          if (delta / ri > wall_ratio_max) wall_ratio_max = delta / ri;
        }
      },
      kinetic_t, kinetic_r, gravity, Kokkos::Max<double>(max_speed2), contacts, elastic, Kokkos::Max<double>(max_ratio),
      wall_elastic, Kokkos::Max<double>(wall_ratio));
  // Over every process: the sums, the maxima, the grain count.
  const auto& comm = parallel::world();
  double sums[6] = {kinetic_t, kinetic_r, gravity, elastic, wall_elastic, static_cast<double>(n)};
  comm.sum(sums, 6);
  double maxima[3] = {max_speed2, max_ratio, wall_ratio};
  comm.max(maxima, 3);
  contacts = comm.sum(contacts);
  d.kinetic_translational = sums[0];
  d.kinetic_rotational = sums[1];
  d.potential_gravity = sums[2];
  d.max_speed = std::sqrt(std::max(0.0, maxima[0]));  // 0 grains: the Max identity is -inf
  d.contacts = list_.half ? contacts : contacts / 2;
  d.potential_elastic = sums[3] + sums[4];
  d.coordination = sums[5] > 0 ? 2.0 * static_cast<double>(d.contacts) / sums[5] : 0.0;
  d.max_overlap_ratio = std::max({0.0, maxima[1], maxima[2]});  // 0 when nothing touches
  d.wall_force = wall_forces();
  return d;
}

template <class ExecSpace>
double DemSystem<ExecSpace>::max_speed() {
  synchronize();
  const auto v = particles_.v;
  double m2 = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::max_speed", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i, double& m) {
        const double s2 = v(i, 0) * v(i, 0) + v(i, 1) * v(i, 1) + v(i, 2) * v(i, 2);
        if (s2 > m) m = s2;
      },
      Kokkos::Max<double>(m2));
  return std::sqrt(std::max(0.0, parallel::world().max(m2)));
}

template <class ExecSpace>
double DemSystem<ExecSpace>::solid_volume() {
  const auto radius = particles_.radius;
  double v = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::solid_volume", Kokkos::RangePolicy<ExecSpace>(space_, 0, static_cast<int>(particles_.n)),
      KOKKOS_LAMBDA(const int i, double& acc) {
        const double r = radius(i);
        acc += 4.0 / 3.0 * M_PI * r * r * r;
      },
      v);
  return parallel::world().sum(v);
}

#define SHOAL_INSTANTIATE_DEM_DIAGNOSTICS(SPACE)     \
  template Diagnostics DemSystem<SPACE>::diagnostics(); \
  template double DemSystem<SPACE>::max_speed();     \
  template double DemSystem<SPACE>::solid_volume();
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM_DIAGNOSTICS)

}  // namespace shoal::dem
