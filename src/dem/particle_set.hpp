// Particle state as structure-of-arrays Kokkos Views in one memory space.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Kokkos_Core.hpp>

namespace shoal::dem {

/// Host-side copy of particle state: what generators make and writers read.
struct HostParticles {
  std::vector<double> position, velocity, angular_velocity;  // n*3
  std::vector<double> radius;                                // n
  std::vector<std::int64_t> id;                              // n, global ids
  std::size_t size() const { return radius.size(); }
  void resize(std::size_t n) {
    position.assign(3 * n, 0.0);
    velocity.assign(3 * n, 0.0);
    angular_velocity.assign(3 * n, 0.0);
    radius.assign(n, 0.0);
    id.assign(n, 0);
  }
};

template <class MemorySpace>
struct ParticleSet {
  using vector_view = Kokkos::View<double* [3], MemorySpace>;
  using scalar_view = Kokkos::View<double*, MemorySpace>;
  std::size_t n = 0;
  vector_view x, v, w, f, t;  // position, velocity, angular velocity, force, torque
  scalar_view radius;
  Kokkos::View<std::int64_t*, MemorySpace> id;
  double mass_per_cubed_radius = 0;  // rho * 4/3 pi: mass and inertia follow from the radius

  KOKKOS_INLINE_FUNCTION double mass(int i) const {
    const double r = radius(i);
    return mass_per_cubed_radius * r * r * r;
  }
  KOKKOS_INLINE_FUNCTION double inertia(int i) const {
    const double r = radius(i);
    return 0.4 * mass_per_cubed_radius * r * r * r * r * r;
  }

  void allocate(std::size_t count, double density) {
    mass_per_cubed_radius = density * 4.0 / 3.0 * 3.14159265358979323846;
    n = count;
    x = vector_view("shoal::dem::position", n);
    v = vector_view("shoal::dem::velocity", n);
    w = vector_view("shoal::dem::angular_velocity", n);
    f = vector_view("shoal::dem::force", n);
    t = vector_view("shoal::dem::torque", n);
    radius = scalar_view("shoal::dem::radius", n);
    id = Kokkos::View<std::int64_t*, MemorySpace>("shoal::dem::id", n);
  }

  /// Device bytes held per particle by the state arrays above.
  static constexpr std::size_t bytes_per_particle() { return 5 * 3 * 8 + 8 + 8; }
};

}  // namespace shoal::dem
