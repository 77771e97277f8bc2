// Scenes for tests, written as TOML text so that tests go through the same
// parser and validation as users' files.
#pragma once

#include <sstream>
#include <string>

#include "core/scene.hpp"
#include "dem/particle_set.hpp"

namespace shoal::test {

/// A box scene with no generated grains (tests place their own); `extra` is
/// appended verbatim, so later keys of a repeated section are not allowed:
/// pass everything through the arguments or `extra` sections not used here.
struct SceneText {
  std::string domain_hi = "[0.1, 0.1, 0.1]";
  std::string periodic = "[false, false, false]";
  std::string gravity = "[0.0, 0.0, 0.0]";
  bool walls = true;
  double diameter = 0.02;
  double density = 2500;
  double youngs_modulus = 1e8;
  double poisson_ratio = 0.3;
  std::string model = "hertz_mindlin";
  std::string damping = "exact";
  double restitution = 1.0;
  double friction = 0.0;
  double t_end = 1.0;
  double dt_factor = 50;
  double impact_velocity = 1.0;
  std::string force_list = "auto";
  long sort_interval = 20;
  std::string extra_contact;  // more [contact] keys
  std::string extra;          // whole extra sections, e.g. [[wall]] entries

  std::string str() const {
    std::ostringstream s;
    s.precision(17);
    s << "[domain]\nlo = [0.0, 0.0, 0.0]\nhi = " << domain_hi << "\nperiodic = " << periodic
      << "\ngravity = " << gravity << "\nwalls = " << (walls ? "true" : "false") << "\n"
      << "[particles]\ncount = 0\ndiameter = " << diameter << "\n"
      << "[particles.material]\ndensity = " << density << "\nyoungs_modulus = " << youngs_modulus
      << "\npoisson_ratio = " << poisson_ratio << "\n"
      << "[contact]\nmodel = \"" << model << "\"\ndamping = \"" << damping << "\"\nrestitution = "
      << restitution << "\nfriction = " << friction << "\n" << extra_contact << "\n"
      << "[time]\nt_end = " << t_end << "\ndt_factor = " << dt_factor
      << "\nimpact_velocity = " << impact_velocity << "\n"
      << "[neighbors]\nforce_list = \"" << force_list << "\"\nsort_interval = " << sort_interval
      << "\n[output]\nprogress = \"never\"\n"
      << extra;
    return s.str();
  }
  core::Scene scene() const { return core::load_scene_text(str(), "test-scene.toml"); }
};

/// Appends one grain to a host particle set.
inline void add_grain(dem::HostParticles& h, double x, double y, double z, double radius,
                      double vx = 0, double vy = 0, double vz = 0) {
  const std::size_t i = h.size();
  // push_back rather than insert({...}): GCC 12 -O3 warns falsely (-Wstringop-overflow) on the latter.
  for (double c : {x, y, z}) h.position.push_back(c);
  for (double c : {vx, vy, vz}) h.velocity.push_back(c);
  for (int c = 0; c < 3; ++c) h.angular_velocity.push_back(0.0);
  h.radius.push_back(radius);
  h.id.push_back(static_cast<std::int64_t>(i));
}

}  // namespace shoal::test
