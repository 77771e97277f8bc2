// What scene validation needs from the DEM layer, declared without Kokkos so
// that the scene parser stays host-only code (see core/scene.hpp).
#pragma once

#include <string>

#include "core/scene.hpp"

namespace shoal::dem {

/// A user dt larger than contact_time / kMinStepsPerContact is refused unless
/// time.force_dt = true.
inline constexpr double kMinStepsPerContact = 10.0;

/// Fills scene.time.{contact_time, contact_time_pair, stability_limit, dt} from the smallest
/// grain diameter `d_min` and validates a user dt: returns why a given dt is refused, or "".
std::string resolve_time_step(core::Scene& scene, double d_min);

/// Number of lattice sites the particle region holds (particles.count may not exceed it).
long lattice_capacity(const core::ParticleSpec& spec);

}  // namespace shoal::dem
