#include "dem/packing.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <utility>

#include "io/hdf5_io.hpp"

namespace shoal::dem {

double sample_truncated_normal(std::mt19937_64& rng, double mean, double relative_std,
                               double truncation) {
  if (relative_std <= 0) return mean;
  std::normal_distribution<double> normal(0.0, 1.0);
  double z;
  do {
    z = normal(rng);
  } while (std::fabs(z) > truncation);
  return mean * (1.0 + relative_std * z);
}

namespace {
std::array<long, 3> lattice_sites(const core::ParticleSpec& p) {
  const double pitch = p.spacing_factor * p.max_diameter();
  std::array<long, 3> sites{};
  for (std::size_t a = 0; a < 3; ++a)
    sites[a] = std::max(0L, static_cast<long>(std::floor((p.region_hi[a] - p.region_lo[a]) / pitch)));
  return sites;
}
}  // namespace

long lattice_capacity(const core::ParticleSpec& spec) {
  const auto s = lattice_sites(spec);
  return s[0] * s[1] * s[2];
}

HostParticles generate_lattice(const core::Scene& scene) {
  const auto& p = scene.particles;
  const double d_max = p.max_diameter();
  const double pitch = p.spacing_factor * d_max;
  const std::array<long, 3> sites = lattice_sites(p);
  if (p.count > lattice_capacity(p))
    throw std::invalid_argument("shoal::dem: particles.count exceeds the lattice capacity");  // validated by load_scene

  // Fill the layers nearest the floor first: order axes so the one most
  // aligned with gravity varies slowest, starting from the side gravity points to.
  std::array<int, 3> order{0, 2, 1};
  const int g_axis = scene.gravity_axis() < 0 ? 1 : scene.gravity_axis();  // no gravity: fill along y
  {
    int k = 0;
    for (int a = 0; a < 3; ++a)
      if (a != g_axis) order[static_cast<std::size_t>(k++)] = a;
    order[2] = g_axis;
  }
  const bool from_top = scene.gravity[static_cast<std::size_t>(g_axis)] > 0;

  std::mt19937_64 rng(p.seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double jitter = std::min(p.jitter * p.diameter, 0.5 * (pitch - d_max));

  HostParticles out;
  out.resize(static_cast<std::size_t>(p.count));
  const auto n0 = sites[static_cast<std::size_t>(order[0])];
  const auto n1 = sites[static_cast<std::size_t>(order[1])];
  for (std::int64_t k = 0; k < p.count; ++k) {
    const long i0 = k % n0, i1 = (k / n0) % n1, i2 = k / (n0 * n1);
    std::array<long, 3> idx{};
    idx[static_cast<std::size_t>(order[0])] = i0;
    idx[static_cast<std::size_t>(order[1])] = i1;
    idx[static_cast<std::size_t>(order[2])] =
        from_top ? sites[static_cast<std::size_t>(order[2])] - 1 - i2 : i2;
    const auto uk = static_cast<std::size_t>(k);
    for (std::size_t a = 0; a < 3; ++a) {
      out.position[3 * uk + a] =
          p.region_lo[a] + (static_cast<double>(idx[a]) + 0.5) * pitch + jitter * unit(rng);
      out.velocity[3 * uk + a] = p.velocity[a] + p.velocity_noise * (p.velocity_noise > 0 ? normal(rng) : 0.0);
    }
    out.radius[uk] = 0.5 * sample_truncated_normal(rng, p.diameter, p.diameter_std, p.diameter_truncation);
    out.id[uk] = k;
  }
  return out;
}

HostParticles read_packing(const std::string& path, io::ContactTable* springs) {
  io::ParticleFrame frame = io::read_particle_frame(path);
  HostParticles out;
  out.resize(frame.n);
  bool has_position = false, has_radius = false;
  for (const auto& f : frame.reals) {
    if (f.name == "position" && f.components == 3) { out.position = f.data; has_position = true; }
    if (f.name == "velocity" && f.components == 3) out.velocity = f.data;
    if (f.name == "angular_velocity" && f.components == 3) out.angular_velocity = f.data;
    if (f.name == "radius" && f.components == 1) { out.radius = f.data; has_radius = true; }
  }
  if (!has_position || !has_radius)
    throw std::runtime_error("shoal::io: " + path + ": a packing needs /position (n x 3) and /radius (n)");
  std::iota(out.id.begin(), out.id.end(), 0);
  for (const auto& f : frame.ints)
    if (f.name == "id" && f.components == 1) out.id = f.data;
  if (springs) *springs = std::move(frame.contacts);
  return out;
}

HostParticles tile_packing(const HostParticles& base, const std::array<int, 3>& copies,
                           const std::array<double, 3>& period) {
  if (copies == std::array<int, 3>{1, 1, 1}) return base;
  const std::size_t n = base.size();
  std::int64_t max_id = -1;
  for (auto id : base.id) max_id = std::max(max_id, id);
  HostParticles out;
  out.resize(n * static_cast<std::size_t>(copies[0] * copies[1] * copies[2]));
  std::size_t k = 0;
  std::int64_t copy = 0;
  for (int cz = 0; cz < copies[2]; ++cz)
    for (int cy = 0; cy < copies[1]; ++cy)
      for (int cx = 0; cx < copies[0]; ++cx, ++copy) {
        const double shift[3] = {cx * period[0], cy * period[1], cz * period[2]};
        for (std::size_t i = 0; i < n; ++i, ++k) {
          for (std::size_t a = 0; a < 3; ++a) {
            out.position[3 * k + a] = base.position[3 * i + a] + shift[a];
            out.velocity[3 * k + a] = base.velocity[3 * i + a];
            out.angular_velocity[3 * k + a] = base.angular_velocity[3 * i + a];
          }
          out.radius[k] = base.radius[i];
          out.id[k] = base.id[i] + copy * (max_id + 1);
        }
      }
  return out;
}

HostParticles make_initial_particles(const core::Scene& scene, io::ContactTable* springs) {
  const auto& p = scene.particles;
  if (springs) *springs = io::ContactTable{};
  if (p.generator == "file") {
    const bool untiled = p.tile == std::array<int, 3>{1, 1, 1};
    return tile_packing(read_packing(p.from, untiled ? springs : nullptr), p.tile, p.tile_period);
  }
  return generate_lattice(scene);
}

}  // namespace shoal::dem
