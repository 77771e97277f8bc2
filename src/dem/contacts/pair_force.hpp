// One grain pair's contact: the geometry (normal, overlap, reduced radius and mass, the
// contact point's relative velocity) around the contact law, and where a contact pass adds
// the result.
#pragma once

#include "dem/grain_access.hpp"
#include "kernels/contact/contact_law.hpp"
#include "kernels/kokkos_compat.hpp"

namespace shoal::dem {

/// Force of the pair (i, j) on i and the torques on both, for a pair known to
/// overlap: d = x_j - x_i (minimum image), dist2 = |d|^2 < (r_i + r_j)^2.
struct PairResult {
  Vec3 force_i, torque_i, torque_j;
  Vec3 normal;       // unit vector from i to j
  double delta = 0;  // overlap
};

KOKKOS_INLINE_FUNCTION PairResult pair_force(const contact::PairLaw& law, const Vec3& d, double dist2,
                                             double ri, double rj, double mi, double mj, const Vec3& vi,
                                             const Vec3& vj, const Vec3& wi, const Vec3& wj, Vec3& spring,
                                             double dt, Vec3* rolling = nullptr) {
  const double dist = shoal::sqrt(dist2);
  const Vec3 n = (1.0 / dist) * d;
  const double delta = ri + rj - dist;
  // R* and m* with one division.
  const double r_sum = ri + rj, m_sum = mi + mj;
  const double inv = 1.0 / (r_sum * m_sum);
  const double r_eff = ri * rj * m_sum * inv;
  const double m_eff = mi * mj * r_sum * inv;
  const Vec3 v_rel = (vi - vj) + cross(ri * wi + rj * wj, n);
  double i_eff = 0;
  if (law.rolling_spin_limit > 0 || law.rolling_spring) {
    const double ii = sphere_inertia(mi, ri), ij = sphere_inertia(mj, rj);
    i_eff = ii * ij / (ii + ij);
  }
  const contact::ContactForce c =
      contact::evaluate_contact(law, delta, r_eff, m_eff, n, v_rel, wi - wj, spring, dt, i_eff, rolling);
  PairResult out;
  out.force_i = c.force;
  out.torque_i = cross(ri * n, c.tangential) + c.rolling_torque;
  out.torque_j = cross(rj * n, c.tangential) - c.rolling_torque;
  out.normal = n;
  out.delta = delta;
  return out;
}

/// Where a contact pass adds its sums: force and torque rows f, t (the grains' views, or
/// references to a ScatterView's accesses, which do not copy). operator(): a row's own sum to its grain; react: a half-list
/// pair's reaction to the partner j.
template <class Forces, class Torques>
struct AddToGrain {
  Forces f;
  Torques t;
  KOKKOS_INLINE_FUNCTION void operator()(int i, const Vec3& fi, const Vec3& ti) const {
    f(i, 0) += fi.x; f(i, 1) += fi.y; f(i, 2) += fi.z;
    t(i, 0) += ti.x; t(i, 1) += ti.y; t(i, 2) += ti.z;
  }
  KOKKOS_INLINE_FUNCTION void react(int j, const PairResult& r) const {
    f(j, 0) -= r.force_i.x; f(j, 1) -= r.force_i.y; f(j, 2) -= r.force_i.z;
    t(j, 0) += r.torque_j.x; t(j, 1) += r.torque_j.y; t(j, 2) += r.torque_j.z;
  }
};

}  // namespace shoal::dem
