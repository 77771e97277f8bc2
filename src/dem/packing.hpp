// Initial particle sets: generated (lattice with jitter) or read from a packing file.
#pragma once

#include <array>
#include <random>
#include <string>

#include "core/scene.hpp"
#include "dem/scene_checks.hpp"
#include "dem/particle_set.hpp"

namespace shoal::dem {

/// Diameter drawn from a normal distribution truncated at +-truncation standard deviations.
double sample_truncated_normal(std::mt19937_64& rng, double mean, double relative_std,
                               double truncation);

/// Grains on a lattice of pitch spacing_factor * largest diameter filling the
/// region from its lowest layer (against gravity) up, each offset by a random
/// jitter too small to make contacts. Throws SceneError when `count` grains do
/// not fit.
HostParticles generate_lattice(const core::Scene& scene);

/// Reads position, radius and (when present) velocity, angular_velocity, id.
HostParticles read_packing(const std::string& path);

/// Copies of a packing shifted by multiples of `period` (a packing made in a
/// periodic box tiles into a larger periodic box with every contact intact).
HostParticles tile_packing(const HostParticles& base, const std::array<int, 3>& copies,
                           const std::array<double, 3>& period);

/// Whatever the scene's [particles] section asks for.
HostParticles make_initial_particles(const core::Scene& scene);

}  // namespace shoal::dem
