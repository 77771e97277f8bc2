// What a neighbour-list build does per grain beside the list: it wraps the position into the
// box, and remembers it (the rebuild rule's reference) and the static walls within reach of it
// (the wall pass's culling).
#pragma once

#include <Kokkos_Core.hpp>

#include "dem/box.hpp"
#include "dem/grain_access.hpp"

namespace shoal::dem {

/// Positions of the first n grains back into the box along periodic axes (a free function:
/// CUDA forbids device lambdas in private members).
template <class ExecSpace, class Positions>
void wrap_positions(const ExecSpace& space, const Positions& x, int n, const Box b) {
  Kokkos::parallel_for(
      "shoal::dem::wrap_periodic", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        for (int a = 0; a < 3; ++a) x(i, a) = b.wrap(a, x(i, a));
      });
}

/// The build position, in single precision: it only enters a comparison with skin/2.
template <class Out, class Positions>
struct BuildPositions {
  Out x_build;
  Positions x;
  KOKKOS_INLINE_FUNCTION void operator()(int i) const {
    for (int c = 0; c < 3; ++c) x_build(i, c) = static_cast<float>(x(i, c));
  }
};

/// Bit k of near(i): wall k lies within r + reach of grain i's build position (geometry only:
/// a removed gate counts as near, the wall pass skips it anyway).
template <class Near, class BuildPositions, class Radii, class Walls>
struct NearWalls {
  Near near;
  BuildPositions x_build;
  Radii radius;
  Walls walls;
  int nw;
  double reach, time;
  KOKKOS_INLINE_FUNCTION void operator()(int i) const {
    const Vec3 xi{x_build(i, 0), x_build(i, 1), x_build(i, 2)};
    int bits = 0;
    for (int k = 0; k < nw; ++k) {
      Vec3 nrm;
      if (walls(k).overlap(xi, radius(i) + reach, time, nrm) > 0) bits |= 1 << k;
    }
    near(i) = bits;
  }
};

}  // namespace shoal::dem
