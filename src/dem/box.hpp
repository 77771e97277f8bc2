// The simulation box: bounds and periodic axes, with the minimum-image separation.
#pragma once

#include "kernels/vec3.hpp"

namespace shoal::dem {

struct Box {
  double lo[3] = {0, 0, 0};
  double length[3] = {1, 1, 1};
  double inv_length[3] = {1, 1, 1};
  int periodic[3] = {0, 0, 0};
  int any_periodic = 0;

  void set(int axis, double lo_, double length_, bool periodic_) {
    lo[axis] = lo_;
    length[axis] = length_;
    inv_length[axis] = 1.0 / length_;
    periodic[axis] = periodic_ ? 1 : 0;
    any_periodic = periodic[0] | periodic[1] | periodic[2];
  }

  /// x_j - x_i, wrapped to the nearest periodic image.
  KOKKOS_INLINE_FUNCTION Vec3 separation(const Vec3& xi, const Vec3& xj) const {
    double d[3] = {xj.x - xi.x, xj.y - xi.y, xj.z - xi.z};
    if (any_periodic)
      for (int a = 0; a < 3; ++a)
        if (periodic[a]) d[a] -= length[a] * shoal::floor(d[a] * inv_length[a] + 0.5);
    return {d[0], d[1], d[2]};
  }

  /// A position moved back into the box along periodic axes.
  KOKKOS_INLINE_FUNCTION double wrap(int a, double x) const {
    if (!periodic[a]) return x;
    return x - length[a] * shoal::floor((x - lo[a]) / length[a]);
  }
};

}  // namespace shoal::dem
