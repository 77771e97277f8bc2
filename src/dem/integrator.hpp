// Velocity Verlet's kick, grain by grain, with the coupling's semi-implicit drag and the
// bookkeeping of the impulse the fluid gave.
#pragma once

#include "dem/grain_access.hpp"

namespace shoal::dem {

/// One grain's kick of length h, shared by kick() and kick_drift(): v' = (v + h F/m + (h beta/m) u_f)
/// / (1 + h beta/m) with the drag semi-implicit (explicit drag is already in F), and the
/// impulse the fluid gave (drag and dynamic-pressure force; buoyancy excluded) booked for the
/// coupling's momentum settlement.
template <class Particles, class Hydro, class Groups>
struct GrainKick {
  Particles p;
  Hydro hy;
  Groups group;  // empty: every grain is free
  bool semi_implicit = false, book = false, grouped = false;
  double buoyancy = 0;  // rho_f 4/3 pi
  double g[3] = {0, 0, 0};
  double plate_v[3] = {0, 0, 0};

  /// `kicks` kicks of h in a row (the deferred closing half kick and the opening one); the
  /// grain's new velocity also into `v_out`. The views are read once and written once: a
  /// loop over components that stored into one view and read the next went through memory
  /// for every component (the compiler cannot prove the views apart), half of this pass's
  /// time on the wet columns.
  KOKKOS_INLINE_FUNCTION void operator()(int i, double h, int kicks = 1) const {
    Vec3 v;
    (*this)(i, h, kicks, v);
  }

  KOKKOS_INLINE_FUNCTION void operator()(int i, double h, int kicks, Vec3& v_out) const {
    if (grouped && group(i) != 0) {  // fixed grains rest, plate grains move with the plate
      const bool plate = group(i) == 2;
      for (int c = 0; c < 3; ++c) {
        p.v(i, c) = plate ? plate_v[c] : 0.0;
        p.w(i, c) = 0.0;
      }
      v_out = plate ? Vec3{plate_v[0], plate_v[1], plate_v[2]} : Vec3{};
      return;
    }
    const double a = h / p.mass(i), b = h / p.inertia(i);
    const double drag = (semi_implicit || book) ? hy.drag(i) : 0.0;
    const double k = semi_implicit ? a * drag : 0.0;
    const double r = p.radius(i);
    double v[3], w[3], f[3], t[3], uf[3] = {0, 0, 0}, imp[3] = {0, 0, 0}, hf[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
      v[c] = p.v(i, c);
      w[c] = p.w(i, c);
      f[c] = p.f(i, c);
      t[c] = p.t(i, c);
      if (semi_implicit || book) uf[c] = hy.fluid_velocity(i, c);
      if (book) {
        imp[c] = hy.impulse(i, c);
        hf[c] = hy.force(i, c);
      }
    }
    for (int kick = 0; kick < kicks; ++kick)
      for (int c = 0; c < 3; ++c) {
        const double v0 = v[c];
        const double target = semi_implicit ? k * uf[c] : 0.0;
        v[c] = (v0 + a * f[c] + target) / (1 + k);
        w[c] += b * t[c];
        // explicit drag: at the velocity before the kick (what the force held, to O(h))
        if (book) imp[c] += h * (hf[c] + buoyancy * r * r * r * g[c] + drag * (uf[c] - (semi_implicit ? v[c] : v0)));
      }
    for (int c = 0; c < 3; ++c) {
      p.v(i, c) = v[c];
      p.w(i, c) = w[c];
      if (book) hy.impulse(i, c) = imp[c];
    }
    v_out = Vec3{v[0], v[1], v[2]};
  }
};

/// kick(): every grain's kick of h.
template <class Kick>
struct KickAll {
  Kick kick;
  double h;
  KOKKOS_INLINE_FUNCTION void operator()(int i) const { kick(i, h); }
};

/// kick_drift(): `kicks` kicks of h (the deferred closing half kick and the opening one), then
/// the drift x += dt v; reduces the largest squared displacement from the build position.
template <class Kick, class Particles, class BuildPositions>
struct KickDrift {
  Kick kick;
  Particles p;
  BuildPositions x0;
  double h, dt;
  int kicks;
  KOKKOS_INLINE_FUNCTION void operator()(int i, double& m) const {
    Vec3 v;
    kick(i, h, kicks, v);
    const double x[3] = {p.x(i, 0) + dt * v.x, p.x(i, 1) + dt * v.y, p.x(i, 2) + dt * v.z};
    double d2 = 0;
    for (int c = 0; c < 3; ++c) {
      p.x(i, c) = x[c];
      const double d = x[c] - x0(i, c);
      d2 += d * d;
    }
    if (d2 > m) m = d2;
  }
};

}  // namespace shoal::dem
