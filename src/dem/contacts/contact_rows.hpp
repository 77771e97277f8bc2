// The grain-grain contacts of list rows: the portable scalar row (every backend) and the
// touch flags and springs it keeps.
#pragma once

#include "dem/box.hpp"
#include "dem/contacts/pair_force.hpp"
#include "dem/neighbor_list.hpp"
#include "dem/particle_set.hpp"

namespace shoal::dem {

/// The contacts of grain i over its list row: sums the force and torque on i,
/// hands each contact to `partner(j, result)` (the half list adds the reaction
/// to j there), and keeps the touch flags and springs of the row.
template <class MemorySpace>
struct ContactSweep {
  ParticleSet<MemorySpace> p;
  Kokkos::View<int*, MemorySpace> offsets, nbr;
  Kokkos::View<float* [3], MemorySpace> hist;
  contact::PairLaw law;
  Box box;
  double dt;
  bool update_history;  // false: evaluate forces, leave flags and springs as they are
  Kokkos::View<float* [3], MemorySpace> roll{};  // rolling springs (rolling = true)
  bool rolling = false;

  /// One row, one contact at a time.
  template <class Partner>
  KOKKOS_INLINE_FUNCTION void operator()(int i, Vec3& fi, Vec3& ti, Partner&& partner) const {
    // The rolling springs' test hoisted out of the row: without them the contact law's spring
    // branch folds away (measured 8% of the step when tested per contact).
    if (rolling) row<true>(i, fi, ti, partner);
    else row<false>(i, fi, ti, partner);
  }

  /// Rows [begin, end) one contact at a time: their reactions to `partner(j, result)`, each
  /// row's own sum to `commit(i, force, torque)`.
  template <class Partner, class Commit>
  KOKKOS_INLINE_FUNCTION void rows(int begin, int end, Partner& partner, Commit&& commit) const {
    for (int i = begin; i < end; ++i) {
      Vec3 fi{}, ti{};
      (*this)(i, fi, ti, partner);
      commit(i, fi, ti);
    }
  }

  template <bool Rolling, class Partner>
  KOKKOS_INLINE_FUNCTION void row(int i, Vec3& fi, Vec3& ti, Partner& partner) const {
    const Vec3 xi = load(p.x, i), vi = load(p.v, i), wi = load(p.w, i);
    const double ri = p.radius(i), mi = p.mass(i);
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      const int code = nbr(k);
      const int j = neighbor_index(code);
      const Vec3 d = box.separation(xi, load(p.x, j));
      const double dist2 = norm2(d);
      const double reach = ri + p.radius(j);
      if (dist2 >= reach * reach || dist2 <= 0) {
        // Apart: only the geometry was read; the spring is dropped.
        if (update_history && neighbor_touching(code)) nbr(k) = j;
        continue;
      }
      Vec3 spring = neighbor_touching(code) ? load(hist, k) : Vec3{};
      Vec3 theta = Rolling && neighbor_touching(code) ? load(roll, k) : Vec3{};
      if (update_history && !neighbor_touching(code)) nbr(k) = ~j;
      const PairResult r = pair_force(law, d, dist2, ri, p.radius(j), mi, p.mass(j), vi, load(p.v, j), wi,
                                      load(p.w, j), spring, dt, Rolling ? &theta : nullptr);
      fi += r.force_i;
      ti += r.torque_i;
      partner(j, r);
      if (update_history) {
        store(hist, k, spring);
        if (Rolling) store(roll, k, theta);
      }
    }
  }
};

}  // namespace shoal::dem
