// Per-grain access shared by the DEM passes: 3-vectors in and out of (n x 3) Views, the
// single-precision springs, the sphere's moment of inertia.
#pragma once

#include <Kokkos_Core.hpp>

#include "kernels/vec3.hpp"

namespace shoal::dem {

/// Moment of inertia of a solid sphere, as ParticleSet::inertia; read by the contact law only
/// under a rolling spin limit or a rolling spring.
KOKKOS_INLINE_FUNCTION double sphere_inertia(double m, double r) { return 0.4 * m * r * r; }

template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 load(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}

/// Springs are stored in single precision: they are small displacements whose
/// relative precision 1e-7 is far below the accuracy of the contact model.
template <class View>
KOKKOS_FORCEINLINE_FUNCTION void store(const View& v, int i, const Vec3& x) {
  v(i, 0) = static_cast<float>(x.x);
  v(i, 1) = static_cast<float>(x.y);
  v(i, 2) = static_cast<float>(x.z);
}

}  // namespace shoal::dem
