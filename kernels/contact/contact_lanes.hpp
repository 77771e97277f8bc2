// Hertz–Mindlin grain–grain contacts evaluated W at a time (host SIMD).
//
// Each pair's law is one dependent chain: |d|, then sqrt(R* delta), then sqrt(m* S_n), then
// the Coulomb cap's root and division. The host contact rows gather the touching pairs of a
// run of rows into W lanes without branching on each entry (the branch, not the law, was
// where the scalar row lost its time: docs/performance.md, 2026-12-16) and evaluate the W
// of them side by side, in SIMD registers on CPUs (W = host_lanes there). The law is exactly that of
// pair_force + evaluate_contact (contact_law.hpp) for the Hertz–Mindlin model without
// rolling resistance, written without branches (both sides of each test computed, one
// selected), term for term in the same order; test ContactLanes.MatchTheScalarLaw.
#pragma once

#include "contact_law.hpp"

namespace shoal::contact {

/// Pairs per lane set of the host contact rows: one 512-bit register of doubles (AVX-512), two
/// of 256 bits (AVX2); measured against 4 and 16 on the 10^5 bed (docs/performance.md).
inline constexpr int host_lanes = 8;

template <int W>
struct ContactLanes {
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
    const double g8 = 8.0 * law.effective_shear, gamma = law.damping_gamma;
    const double tdr = law.tangential_damping_ratio, mu = law.friction;
    const double floor_fn = law.allow_attraction ? -1e308 : 0.0;
#ifdef _OPENMP
#pragma omp simd
#endif
    for (int l = 0; l < W; ++l) {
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
      const double a = shoal::sqrt(r_eff * dl);
      const double f_elastic = e43 * a * dl, s_n = e2 * a;
      const double vn = w0 * n0 + w1 * n1 + w2 * n2;
      const double c_n = gamma * shoal::sqrt(m_eff * s_n);
      const double fn_raw = f_elastic + c_n * vn;
      const double fn = floor_fn < fn_raw ? fn_raw : floor_fn;
      const double vt0 = w0 - vn * n0, vt1 = w1 - vn * n1, vt2 = w2 - vn * n2;
      // the spring rotated into the tangent plane with its length kept
      const double s0 = sx[l], s1 = sy[l], s2 = sz[l];
      const double s_len2 = s0 * s0 + s1 * s1 + s2 * s2;
      const double xn = s0 * n0 + s1 * n1 + s2 * n2;
      const double c2 = xn * xn / (s_len2 > 0 ? s_len2 : 1.0);
      const double root = 1.0 / shoal::sqrt(c2 < 1.0 ? 1.0 - c2 : 1.0);
      const double scale = c2 < 1e-4 ? 1.0 + c2 * (0.5 + 0.375 * c2) : (c2 < 1.0 ? root : 0.0);
      double x0 = (s0 - xn * n0) * scale, x1 = (s1 - xn * n1) * scale, x2 = (s2 - xn * n2) * scale;
      x0 += dt * vt0;
      x1 += dt * vt1;
      x2 += dt * vt2;
      // capped_spring with k_t, c_t and the Coulomb cap mu |F_n|
      const double k_t = g8 * a, c_t = c_n * tdr;
      const double cap = mu * (fn < 0 ? -fn : fn);
      double f0 = -k_t * x0, f1 = -k_t * x1, f2 = -k_t * x2;
      const double spring_len2 = f0 * f0 + f1 * f1 + f2 * f2;
      const bool sliding = spring_len2 > cap * cap;
      const double slide = cap / shoal::sqrt(sliding ? spring_len2 : 1.0);
      const double d0 = f0 - c_t * vt0, d1 = f1 - c_t * vt1, d2 = f2 - c_t * vt2;
      const double d_len2 = d0 * d0 + d1 * d1 + d2 * d2;
      const bool capped = d_len2 > cap * cap;
      const double cut = cap / shoal::sqrt(capped ? d_len2 : 1.0);
      const double ks = sliding ? slide : 1.0;
      x0 *= ks;
      x1 *= ks;
      x2 *= ks;
      const double ds = capped ? cut : 1.0;
      const double t0 = sliding ? f0 * slide : d0 * ds;
      const double t1 = sliding ? f1 * slide : d1 * ds;
      const double t2 = sliding ? f2 * slide : d2 * ds;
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
