// Initial particle sets: generated (lattice with jitter) or read from a packing file.
#pragma once

#include <array>
#include <random>
#include <string>

#include "core/scene.hpp"
#include "dem/scene_checks.hpp"
#include "dem/particle_set.hpp"

namespace shoal::io {
struct ContactTable;
}

namespace shoal::dem {

/// Diameter drawn from a normal distribution truncated at +-truncation standard deviations.
double sample_truncated_normal(std::mt19937_64& rng, double mean, double relative_std,
                               double truncation);

/// Grains on a lattice of pitch spacing_factor * largest diameter filling the
/// region from its lowest layer (against gravity) up, each offset by a random
/// jitter too small to make contacts. Throws SceneError when `count` grains do
/// not fit.
HostParticles generate_lattice(const core::Scene& scene);

/// Reads position, radius and (when present) velocity, angular_velocity, id; and, where
/// `springs` is given, the packing's grain-grain contact springs (/contacts; empty without).
HostParticles read_packing(const std::string& path, io::ContactTable* springs = nullptr);

/// Copies of a packing shifted by multiples of `period` (a packing made in a
/// periodic box tiles into a larger periodic box with every contact intact).
HostParticles tile_packing(const HostParticles& base, const std::array<int, 3>& copies,
                           const std::array<double, 3>& period);

/// Whatever the scene's [particles] section asks for. Where `springs` is given, it receives
/// an untiled packing file's contact springs (a tiled copy's pairs across the copies were
/// never in contact in the preparation, so a tiled packing gives none), read from the same
/// pass over the file.
HostParticles make_initial_particles(const core::Scene& scene, io::ContactTable* springs = nullptr);

}  // namespace shoal::dem
