// Rigid axis-aligned walls as seen by a grain: half-space planes and finite
// two-sided plates (gates), with a schedule that removes or moves them.
#pragma once

#include "contact_law.hpp"

namespace shoal::contact {

struct Wall {
  int kind = 0;      ///< 0: plane (half-space), 1: plate (finite rectangle, two-sided)
  int axis = 0;      ///< normal axis
  int side = 1;      ///< plane: grains on the +axis (1) or -axis (-1) side
  double position = 0;
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};  ///< plate extent in the other two axes
  double open_time = 1e300;  ///< gate: removed or set moving at this time
  int open_mode = 0;         ///< 0: removed, 1: moves with open_velocity
  double open_velocity[3] = {0, 0, 0};
  double drift[3] = {0, 0, 0};  ///< velocity of a servo-controlled wall (its position is moved by the host)
  PairLaw law;

  KOKKOS_INLINE_FUNCTION bool active(double time) const { return !(open_mode == 0 && time >= open_time); }

  KOKKOS_INLINE_FUNCTION Vec3 velocity(double time) const {
    if (open_mode == 1 && time >= open_time)
      return {open_velocity[0] + drift[0], open_velocity[1] + drift[1], open_velocity[2] + drift[2]};
    return {drift[0], drift[1], drift[2]};
  }

  /// Overlap with a sphere (centre c, radius r): returns delta > 0 on contact and
  /// the unit normal n pointing from the sphere to the wall.
  KOKKOS_INLINE_FUNCTION double overlap(const Vec3& c, double r, double time, Vec3& n) const {
    // Scalars, not a local shift[3] indexed by the axis: that array went through the stack
    // and stalled every grain's wall loop on a store-to-load forward (13% of the wall pass).
    const double moved = (open_mode == 1 && time > open_time) ? time - open_time : 0.0;
    const double pos = position + moved * open_velocity[axis];
    if (kind == 0) {
      const double h = side * (c[axis] - pos);
      const double delta = r - h;
      n = Vec3{};
      (axis == 0 ? n.x : (axis == 1 ? n.y : n.z)) = -static_cast<double>(side);
      return delta;
    }
    // Plate: nearest point of the rectangle (its far side is at least r away: apart).
    if (shoal::fabs(c[axis] - pos) >= r) return -1.0;
    const Vec3 q{axis == 0 ? pos : shoal::clamp(c.x, lo[0] + moved * open_velocity[0], hi[0] + moved * open_velocity[0]),
                 axis == 1 ? pos : shoal::clamp(c.y, lo[1] + moved * open_velocity[1], hi[1] + moved * open_velocity[1]),
                 axis == 2 ? pos : shoal::clamp(c.z, lo[2] + moved * open_velocity[2], hi[2] + moved * open_velocity[2])};
    const Vec3 d{c.x - q.x, c.y - q.y, c.z - q.z};
    const double dist = norm(d);
    if (dist >= r || dist <= 0) return -1.0;
    n = (-1.0 / dist) * d;
    return r - dist;
  }
};

}  // namespace shoal::contact
