// Hertz–Mindlin grain–grain contacts evaluated W at a time (host SIMD).
//
// Each pair's law is one dependent chain: |d|, then sqrt(R* delta), then sqrt(m* S_n), then
// the Coulomb cap's root and division. The host contact rows gather the touching pairs of a
// run of rows into W lanes without branching on each entry (the branch, not the law, was
// where the scalar row lost its time: docs/performance.md) and evaluate the W of them side by
// side, in SIMD registers on CPUs (W = host_lanes there). The law is not a second copy: each
// lane runs contact_core (contact_law.hpp), the function evaluate_contact runs for one pair,
// after the Hertz-Mindlin normal elasticity and the pair geometry of pair_force; test
// ContactLanes.MatchTheScalarLaw.
#pragma once

#include "contact_law.hpp"

namespace shoal::contact {

/// Pairs per lane set of the host contact rows: one 512-bit register of doubles (AVX-512), two
/// of 256 bits (AVX2); measured against 4 and 16 on the 10^5 bed (docs/performance.md).
inline constexpr int host_lanes = 8;

template <int W>
struct alignas(64) ContactLanes {  // each lane array one cache line (W = 8)
  // in: separation d = x_j - x_i (its squared length), radii, masses, v_i - v_j,
  //     r_i w_i + r_j w_j, and the tangential spring (updated in place)
  double dx[W], dy[W], dz[W], dist2[W], ri[W], rj[W], mi[W], mj[W];
  double vx[W], vy[W], vz[W], ux[W], uy[W], uz[W];
  double sx[W], sy[W], sz[W];
  // out: force on i, torques on i and j, unit normal i -> j, overlap
  double fx[W], fy[W], fz[W], tix[W], tiy[W], tiz[W], tjx[W], tjy[W], tjz[W];
  double nx[W], ny[W], nz[W], delta[W];

  /// Lanes [0, W) must all hold overlapping pairs (dist2 < (ri + rj)^2, dist2 > 0).
  void evaluate(const PairLaw& law, double dt) {
    const double e43 = (4.0 / 3.0) * law.effective_modulus, e2 = 2.0 * law.effective_modulus;
    const double g8 = 8.0 * law.effective_shear;
    const CoreConstants core = core_constants(law);
#ifdef _OPENMP
#pragma omp simd
#endif
    for (int l = 0; l < W; ++l) {
      // pair_force's geometry (dem/contacts/pair_force.hpp)
      const double dist = shoal::sqrt(dist2[l]);
      const double inv_dist = 1.0 / dist;
      const double n0 = inv_dist * dx[l], n1 = inv_dist * dy[l], n2 = inv_dist * dz[l];
      const double dl = ri[l] + rj[l] - dist;
      const double r_sum = ri[l] + rj[l], m_sum = mi[l] + mj[l];
      const double inv = 1.0 / (r_sum * m_sum);
      const double r_eff = ri[l] * rj[l] * m_sum * inv;
      const double m_eff = mi[l] * mj[l] * r_sum * inv;
      // v_rel = (v_i - v_j) + (r_i w_i + r_j w_j) x n
      const double w0 = vx[l] + (uy[l] * n2 - uz[l] * n1);
      const double w1 = vy[l] + (uz[l] * n0 - ux[l] * n2);
      const double w2 = vz[l] + (ux[l] * n1 - uy[l] * n0);
      // PairLaw::normal_elastic and tangential_stiffness of the Hertz-Mindlin model
      const double a = shoal::sqrt(r_eff * dl);
      double fn, t0, t1, t2, x0, x1, x2;
      contact_core(core, e43 * a * dl, e2 * a, g8 * a, m_eff, n0, n1, n2, w0, w1, w2, sx[l], sy[l], sz[l], dt, fn, t0,
                   t1, t2, x0, x1, x2);
      sx[l] = x0;
      sy[l] = x1;
      sz[l] = x2;
      fx[l] = t0 - fn * n0;
      fy[l] = t1 - fn * n1;
      fz[l] = t2 - fn * n2;
      // torques: (r n) x F_t on i, (r_j n) x F_t on j
      const double a0 = ri[l] * n0, a1 = ri[l] * n1, a2 = ri[l] * n2;
      const double b0 = rj[l] * n0, b1 = rj[l] * n1, b2 = rj[l] * n2;
      tix[l] = a1 * t2 - a2 * t1;
      tiy[l] = a2 * t0 - a0 * t2;
      tiz[l] = a0 * t1 - a1 * t0;
      tjx[l] = b1 * t2 - b2 * t1;
      tjy[l] = b2 * t0 - b0 * t2;
      tjz[l] = b0 * t1 - b1 * t0;
      nx[l] = n0;
      ny[l] = n1;
      nz[l] = n2;
      delta[l] = dl;
    }
  }
};

}  // namespace shoal::contact
