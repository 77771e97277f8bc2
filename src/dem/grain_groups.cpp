// DemSystem's grain groups: grains held fixed and a rigid group of grains moved at the
// velocity its driver sets (the shear cell's servo plate, sim/shear_cell.cpp).
#include "dem/dem_system.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {

template <class ExecSpace>
std::array<std::size_t, 2> DemSystem<ExecSpace>::assign_groups(int axis, double bottom, double top) {
  synchronize();
  const int n = static_cast<int>(particles_.n);
  group_ = Kokkos::View<int*, memory_space>("shoal::dem::group", n);
  auto group = group_;
  auto x = particles_.x;
  std::size_t fixed = 0, plate = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::assign_groups", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, std::size_t& nf, std::size_t& np) {
        const double y = x(i, axis);
        group(i) = y < bottom ? 1 : (y > top ? 2 : 0);
        nf += group(i) == 1;
        np += group(i) == 2;
      },
      fixed, plate);
  const auto& comm = parallel::world();
  std::int64_t counts[2] = {static_cast<std::int64_t>(fixed), static_cast<std::int64_t>(plate)};
  comm.sum(counts, 2);
  grouped_ = true;
  return {static_cast<std::size_t>(counts[0]), static_cast<std::size_t>(counts[1])};
}

template <class ExecSpace>
std::array<double, 3> DemSystem<ExecSpace>::group_force() {
  if (!grouped_) return {0, 0, 0};
  const int n = static_cast<int>(particles_.n);
  auto group = group_;
  auto f = particles_.f;
  // The rigid grains' force, and the backing plane's (the last three sums of the wall pass,
  // read by the first grain) beside it: one reduction, whose result is the only transfer to
  // the host (no staging of the wall sums through a host mirror every step).
  auto sums = wall_sums_;
  const int b = 3 * static_cast<int>(host_walls_.size());
  double grains[3] = {0, 0, 0}, backing[3] = {0, 0, 0};
  Kokkos::parallel_reduce(
      "shoal::dem::group_force", Kokkos::RangePolicy<ExecSpace>(space_, 0, n > 0 ? n : 1),
      KOKKOS_LAMBDA(int i, double& fx, double& fy, double& fz, double& bx, double& by, double& bz) {
        if (i == 0) {
          bx += sums(b);
          by += sums(b + 1);
          bz += sums(b + 2);
        }
        if (i < n && group(i) == 2) {
          fx += f(i, 0);
          fy += f(i, 1);
          fz += f(i, 2);
        }
      },
      grains[0], grains[1], grains[2], backing[0], backing[1], backing[2]);
  double force[3] = {grains[0] + backing[0], grains[1] + backing[1], grains[2] + backing[2]};
  parallel::world().sum(force, 3);  // a driver's decision is every process's
  return {force[0], force[1], force[2]};
}

#define SHOAL_INSTANTIATE_DEM_GROUPS(SPACE)                                              \
  template std::array<std::size_t, 2> DemSystem<SPACE>::assign_groups(int, double, double); \
  template std::array<double, 3> DemSystem<SPACE>::group_force();
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM_GROUPS)

}  // namespace shoal::dem
