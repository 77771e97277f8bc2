// Per-grain contact stress moments, the input of the Love-Weber stress of the
// coarse-graining (analysis/coarse_grain.hpp).
#pragma once

#include <Kokkos_Core.hpp>

#include "dem/dem_system.hpp"

namespace shoal::analysis {

/// S_i = sum over grain i's contacts (grains and walls) of b (x) F, b from the centre to the
/// contact point (the middle of the overlap), F the force on i; symmetric part as xx, yy, zz,
/// xy, xz, yz [N m], rows as in dem.particles(). The Love-Weber stress of a volume V is
/// -(1/V) sum S_i (compression positive). Re-evaluates the contacts of the last force
/// evaluation without advancing any spring.
template <class ExecSpace>
Kokkos::View<double* [6], typename ExecSpace::memory_space> grain_stress(dem::DemSystem<ExecSpace>& dem);

}  // namespace shoal::analysis
