// Second-order upwind (MUSCL) reconstruction of a transported quantity at the
// interface between two samples, with a TVD slope limiter. Host-testable: no Views.
#pragma once

#include "kernels/kokkos_compat.hpp"

namespace shoal::fluid {

/// Slope limiters of the MUSCL reconstruction. `none` is the unlimited
/// second-order upwind (Fromm-type, not TVD); `first_order` is donor cell.
enum class Limiter : int { van_leer = 0, minmod = 1, monotonized_central = 2, none = 3, first_order = 4 };

/// Limited slope from the backward and forward differences of one sample.
KOKKOS_INLINE_FUNCTION double limited_slope(Limiter limiter, double backward, double forward) {
  switch (limiter) {
    case Limiter::van_leer: {
      const double product = backward * forward;
      return product > 0 ? 2 * product / (backward + forward) : 0.0;
    }
    case Limiter::minmod:
      if (backward * forward <= 0) return 0.0;
      return fabs(backward) < fabs(forward) ? backward : forward;
    case Limiter::monotonized_central: {
      if (backward * forward <= 0) return 0.0;
      const double central = 0.5 * (backward + forward);
      const double bound = 2 * min(fabs(backward), fabs(forward));
      const double magnitude = min(fabs(central), bound);
      return central > 0 ? magnitude : -magnitude;
    }
    case Limiter::none: return 0.5 * (backward + forward);
    case Limiter::first_order:
    default: return 0.0;
  }
}

/// Value at the interface between samples q0 and q1 (q_m1, q2 are the next
/// samples outwards) carried by a flux of sign `mass_flux`: reconstructed from
/// the upwind side.
KOKKOS_INLINE_FUNCTION double muscl_interface(Limiter limiter, double q_m1, double q0, double q1,
                                              double q2, double mass_flux) {
  if (mass_flux >= 0) return q0 + 0.5 * limited_slope(limiter, q0 - q_m1, q1 - q0);
  return q1 - 0.5 * limited_slope(limiter, q1 - q0, q2 - q1);
}

}  // namespace shoal::fluid
