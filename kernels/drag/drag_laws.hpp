// Fluid-particle drag laws as momentum-exchange coefficients per unit particle
// volume: F_drag = DgA V_p (u_f - v_p), so the exchange coefficient of the
// two-fluid literature is beta = DgA (1 - eps). Formulas as in MFiX: Syamlal, Rogers &
// O'Brien (1993), MFIX documentation: theory guide, DOE/METC-94/1004; Wen & Yu (1966) with
// Schiller & Naumann's single-sphere law; Gidaspow (1994), Multiphase flow and fluidization;
// Di Felice (1994), Int. J. Multiphase Flow 20, 153; Beetstra, van der Hoef & Kuipers (2007),
// AIChE J. 53, 489 ("bvk"); Stokes drag. Host-testable, no Views.
//
// eps: fluid volume fraction; slip = |u_f - v_p|; d: grain diameter.
#pragma once

#include "kernels/kokkos_compat.hpp"

namespace shoal::drag {

enum class Law : int { syamlal_obrien = 0, wen_yu = 1, gidaspow = 2, di_felice = 3, bvk = 4, stokes = 5 };

/// Dalla Valle's single-sphere drag coefficient.
KOKKOS_INLINE_FUNCTION double dalla_valle_cd(double re) {
  const double s = 0.63 + 4.8 / sqrt(re);
  return s * s;
}

/// Schiller-Naumann (Wen-Yu's single-sphere law), 0.44 above Re = 1000.
KOKKOS_INLINE_FUNCTION double schiller_naumann_cd(double re) {
  return re < 1000 ? 24.0 / re * (1 + 0.15 * pow(re, 0.687)) : 0.44;
}

/// Syamlal-O'Brien terminal-velocity ratio V_r (ratio of the suspension's to an
/// isolated grain's terminal velocity), Re = d slip rho_f / mu_f (no eps).
KOKKOS_INLINE_FUNCTION double syamlal_obrien_vr(double eps, double re, double c1 = 0.8, double d1 = 2.65) {
  const double a = pow(eps, 4.14);
  const double b = eps <= 0.85 ? c1 * pow(eps, 1.28) : pow(eps, d1);
  const double r = 0.06 * re;
  return 0.5 * (a - r + sqrt(r * r + 0.12 * re * (2 * b - a) + a * a));
}

struct DragLaw {
  Law law = Law::syamlal_obrien;
  double c1 = 0.8, d1 = 2.65;  // Syamlal-O'Brien constants (MFiX defaults)

  /// DgA [kg/(m^3 s)]; finite as slip -> 0 (the viscous limit).
  KOKKOS_INLINE_FUNCTION double coefficient(double eps, double slip, double d, double rho_f, double mu_f) const {
    constexpr double tiny_re = 1e-12;  // the laws are all finite as Re -> 0: evaluate just above 0
    const double phi = 1 - eps;
    switch (law) {
      case Law::syamlal_obrien: {
        const double re = max(d * slip * rho_f / mu_f, tiny_re);
        const double vr = syamlal_obrien_vr(eps, re, c1, d1);
        const double re_r = re / vr;
        return 0.75 * mu_f * eps * dalla_valle_cd(re_r) * re_r / (vr * d * d);
      }
      case Law::wen_yu: {
        const double re = max(d * slip * eps * rho_f / mu_f, tiny_re);
        // 0.75 C_D slip eps rho eps^-2.65 / d, with C_D slip written as C_D Re mu / (d eps rho)
        return 0.75 * schiller_naumann_cd(re) * re * mu_f / (d * d) * pow(eps, -2.65);
      }
      case Law::gidaspow: {
        if (eps <= 0.8) return 150 * phi * mu_f / (eps * d * d) + 1.75 * rho_f * slip / d;
        const double re = max(d * slip * eps * rho_f / mu_f, tiny_re);
        return 0.75 * schiller_naumann_cd(re) * re * mu_f / (d * d) * pow(eps, -2.65);
      }
      case Law::di_felice: {
        const double re = max(d * slip * eps * rho_f / mu_f, tiny_re);
        const double lg = 1.5 - log10(re);
        const double chi = 3.7 - 0.65 * exp(-0.5 * lg * lg);
        return 0.75 * dalla_valle_cd(re) * re * mu_f / (d * d) * pow(eps, 1 - chi);
      }
      case Law::bvk: {
        const double re = d * slip * eps * rho_f / mu_f;
        const double e2 = eps * eps;
        double f = 10 * phi / e2 + e2 * (1 + 1.5 * sqrt(phi));
        if (re > 0)
          f += 0.413 * re / (24 * e2) * (1 / eps + 3 * eps * phi + 8.4 * pow(re, -0.343)) /
               (1 + pow(10.0, 3 * phi) * pow(re, -(0.5 + 2 * phi)));
        return f * 18 * mu_f * eps / (d * d);
      }
      case Law::stokes:
      default: return 18 * mu_f / (d * d);
    }
  }
};

/// Slip velocity s at which the drag per unit grain volume, DgA(eps, s) s, equals
/// `force_per_volume` [N/m^3] (bisection on the monotonic balance).
inline double balance_slip(const DragLaw& law, double eps, double d, double rho_f, double mu_f,
                           double force_per_volume) {
  double lo = 0, hi = 1;
  while (law.coefficient(eps, hi, d, rho_f, mu_f) * hi < force_per_volume) hi *= 2;
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (law.coefficient(eps, mid, d, rho_f, mu_f) * mid < force_per_volume ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

/// Terminal slip velocity of an isolated grain under its buoyant weight:
/// DgA(eps, v) v = (rho_s - rho_f) g (eps = 1 for a grain alone).
inline double terminal_velocity(const DragLaw& law, double eps, double d, double rho_s, double rho_f, double mu_f,
                                double g) {
  return balance_slip(law, eps, d, rho_f, mu_f, (rho_s - rho_f) * g);
}

/// Hindered settling of a homogeneous suspension at fluid fraction eps (MFiX "model A",
/// as shoal couples): the mixture's weight is carried by the pressure gradient, so each
/// grain's drag balances eps times its buoyant weight, DgA(eps, s) s = eps (rho_s - rho_f) g.
/// Returns the slip velocity s; in a closed container (no net volume flux) the grains
/// settle at eps s relative to the walls. For Syamlal-O'Brien s = V_r(eps, Re) v_t: its
/// Richardson-Zaki exponent 4.14 is that of the slip velocity (eps^5.14 for the grains).
inline double hindered_slip_velocity(const DragLaw& law, double eps, double d, double rho_s, double rho_f,
                                     double mu_f, double g) {
  return balance_slip(law, eps, d, rho_f, mu_f, eps * (rho_s - rho_f) * g);
}

/// Pressure gradient |dp/dx| [Pa/m] across a fixed bed at fluid fraction eps with superficial
/// velocity U: the fluid's balance eps dp/dx = beta u with beta = (1 - eps) DgA and the
/// interstitial velocity u = U / eps.
inline double bed_pressure_gradient(const DragLaw& law, double eps, double U, double d, double rho_f, double mu_f) {
  return (1 - eps) * law.coefficient(eps, U / eps, d, rho_f, mu_f) * U / (eps * eps);
}

/// Ergun's packed-bed pressure gradient [Pa/m]: 150 mu (1-eps)^2 U / (eps^3 d^2) + 1.75 rho (1-eps) U^2 / (eps^3 d).
inline double ergun_pressure_gradient(double eps, double U, double d, double rho_f, double mu_f) {
  const double phi = 1 - eps, e3 = eps * eps * eps;
  return 150 * mu_f * phi * phi * U / (e3 * d * d) + 1.75 * rho_f * phi * U * U / (e3 * d);
}

}  // namespace shoal::drag
