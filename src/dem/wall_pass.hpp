// A grain against the walls, and the per-grain pass that starts every force evaluation:
// body forces (gravity, the coupling's explicit force) and the wall contacts.
#pragma once

#include "dem/box.hpp"
#include "dem/grain_access.hpp"
#include "kernels/contact/wall.hpp"

namespace shoal::dem {

/// The overlap of a grain with a wall (<= 0: apart; a removed gate is always apart).
KOKKOS_INLINE_FUNCTION double wall_overlap(const contact::Wall& wall, double time, const Vec3& xi, double r,
                                           Vec3& nrm) {
  return wall.active(time) ? wall.overlap(xi, r, time, nrm) : -1.0;
}

/// The contact force of a grain on a wall it overlaps by delta > 0 along nrm.
KOKKOS_INLINE_FUNCTION contact::ContactForce wall_force_on(const contact::Wall& wall, double time, double dt,
                                                          const Vec3& vi, const Vec3& wi, double r, double m,
                                                          const Vec3& nrm, double delta, Vec3& spring,
                                                          Vec3* rolling = nullptr) {
  const Vec3 v_rel = vi + cross(r * wi, nrm) - wall.velocity(time);
  const bool inertia = wall.law.rolling_spin_limit > 0 || wall.law.rolling_spring;
  return contact::evaluate_contact(wall.law, delta, r, m, nrm, v_rel, wi, spring, dt,
                                   inertia ? sphere_inertia(m, r) : 0.0, rolling);
}

/// A grain (centre xi, radius r, mass m) against one wall: false when apart; otherwise the
/// contact force `c` from the spring, the normal `nrm` (grain to wall) and the overlap.
KOKKOS_INLINE_FUNCTION bool wall_contact(const contact::Wall& wall, double time, double dt, const Vec3& xi,
                                         const Vec3& vi, const Vec3& wi, double r, double m, Vec3& spring,
                                         contact::ContactForce& c, Vec3& nrm, double& delta,
                                         Vec3* rolling = nullptr) {
  delta = wall_overlap(wall, time, xi, r, nrm);
  if (delta <= 0) return false;
  c = wall_force_on(wall, time, dt, vi, wi, r, m, nrm, delta, spring, rolling);
  return true;
}

/// Body forces (gravity, the coupling's explicit forces) and the walls of one grain: it
/// writes only its own force and torque, so this initialises f and t for the contact pass.
/// A reduction over the grains of the force on each wall (3 per wall, then 3 for a servo
/// plate's backing plane): per-thread partial sums joined in a fixed order, so the wall
/// forces come out the same on every run, and no grain contends for an atomic on them.
template <class Particles, class Hydro, class Walls, class WallHistory, class Mask, class Groups>
struct GrainWalls {
  using value_type = double[];
  unsigned value_count = 3;  // 3 nw + 3
  Particles p;
  Hydro hy;
  Walls walls;
  WallHistory wall_hist;
  Mask wall_mask;
  Groups group;
  contact::PairLaw backing_law;
  Box box;  // walls see the periodic image inside the box (as after a rebuild's wrap)
  int nw = 0;
  double g0 = 0, g1 = 0, g2 = 0, dt = 0, time = 0;
  bool update = true, hydro = false, explicit_drag = false;
  // The rigid group's backing plane (see GroupMotion): free grains only.
  bool backing = false;
  int backing_axis = 1;
  double backing_at = 0;
  Vec3 plate_v{};
  WallHistory wall_roll{};  // rolling springs (rolling = true)
  bool rolling = false;
  // Walls a grain can touch before the next list build: those near its build position and
  // those every grain tests (moving, or across a periodic axis; every wall without culling).
  Mask wall_near{};
  int always = 0;

  KOKKOS_INLINE_FUNCTION void init(double* sums) const {
    for (unsigned k = 0; k < value_count; ++k) sums[k] = 0;
  }
  KOKKOS_INLINE_FUNCTION void join(double* to, const double* from) const {
    for (unsigned k = 0; k < value_count; ++k) to[k] += from[k];
  }
  // Kokkos 3.x joins through volatile references.
  KOKKOS_INLINE_FUNCTION void join(volatile double* to, const volatile double* from) const {
    for (unsigned k = 0; k < value_count; ++k) to[k] += from[k];
  }

  KOKKOS_INLINE_FUNCTION void operator()(int i, double* sums) const {
    if (rolling) grain<true>(i, sums);
    else grain<false>(i, sums);
  }

  template <bool Rolling>
  KOKKOS_INLINE_FUNCTION void grain(int i, double* sums) const {
    const auto& hydro_force = hy.force;
    const auto& hydro_drag = hy.drag;
    const auto& hydro_uf = hy.fluid_velocity;
        const double m = p.mass(i), r = p.radius(i);
        Vec3 f{m * g0, m * g1, m * g2};
        if (hydro) f = f + Vec3{hydro_force(i, 0), hydro_force(i, 1), hydro_force(i, 2)};
        if (explicit_drag) {
          const double b = hydro_drag(i);
          f = f + Vec3{b * (hydro_uf(i, 0) - p.v(i, 0)), b * (hydro_uf(i, 1) - p.v(i, 1)), b * (hydro_uf(i, 2) - p.v(i, 2))};
        }
        Vec3 tq{};
        // Springs of walls not touched last step are stale and never read.
        const int touched = wall_mask(i);
        int touching = 0;
        const int candidates = wall_near(i) | always;
        const Vec3 xi{box.wrap(0, p.x(i, 0)), box.wrap(1, p.x(i, 1)), box.wrap(2, p.x(i, 2))};
        // The grain's velocity for the walls it may touch and for a servo plate's backing plane.
        const bool moving_contacts = candidates || backing;
        const Vec3 vi = moving_contacts ? load(p.v, i) : Vec3{}, wi = moving_contacts ? load(p.w, i) : Vec3{};
        for (int k = 0; candidates && k < nw; ++k) {
          if (!((candidates >> k) & 1)) continue;
          Vec3 nrm;
          const contact::Wall& wall = walls(k);
          const double delta = wall_overlap(wall, time, xi, r, nrm);
          if (delta <= 0) continue;  // most grains touch no wall: their springs are never loaded
          const bool was = (touched >> k) & 1;
          Vec3 spring = was ? Vec3{wall_hist(i, k, 0), wall_hist(i, k, 1), wall_hist(i, k, 2)} : Vec3{};
          Vec3 theta = Rolling && was ? Vec3{wall_roll(i, k, 0), wall_roll(i, k, 1), wall_roll(i, k, 2)} : Vec3{};
          const contact::ContactForce c =
              wall_force_on(wall, time, dt, vi, wi, r, m, nrm, delta, spring, Rolling ? &theta : nullptr);
          f += c.force;
          tq += cross(r * nrm, c.tangential) + c.rolling_torque;
          sums[3 * k + 0] += -c.force.x;
          sums[3 * k + 1] += -c.force.y;
          sums[3 * k + 2] += -c.force.z;
          if (update) {
            wall_hist(i, k, 0) = static_cast<float>(spring.x);
            wall_hist(i, k, 1) = static_cast<float>(spring.y);
            wall_hist(i, k, 2) = static_cast<float>(spring.z);
            if (Rolling) {
              wall_roll(i, k, 0) = static_cast<float>(theta.x);
              wall_roll(i, k, 1) = static_cast<float>(theta.y);
              wall_roll(i, k, 2) = static_cast<float>(theta.z);
            }
          }
          touching |= 1 << k;
        }
        if (update && touching != touched) wall_mask(i) = touching;
        if (backing && group(i) == 0 && xi[backing_axis] + r > backing_at) {
          // Frictionless in effect: the tangential spring starts from zero every step.
          Vec3 nrm{}, spring{};
          (backing_axis == 0 ? nrm.x : (backing_axis == 1 ? nrm.y : nrm.z)) = 1.0;
          const double delta = xi[backing_axis] + r - backing_at;
          const contact::ContactForce c =
              contact::evaluate_contact(backing_law, delta, r, m, nrm, vi + cross(r * wi, nrm) - plate_v, wi, spring, dt);
          f += c.force;
          tq += cross(r * nrm, c.tangential);
          sums[3 * nw + 0] += -c.force.x;
          sums[3 * nw + 1] += -c.force.y;
          sums[3 * nw + 2] += -c.force.z;
        }
        p.f(i, 0) = f.x; p.f(i, 1) = f.y; p.f(i, 2) = f.z;
        p.t(i, 0) = tq.x; p.t(i, 1) = tq.y; p.t(i, 2) = tq.z;
  }
};

}  // namespace shoal::dem
