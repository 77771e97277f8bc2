#include "analysis/breaching.hpp"

#include <cmath>
#include <stdexcept>

namespace shoal::analysis {

double breaching_excess_pressure(const BreachingParameters& p, double x_hat) {
  if (!(p.permeability > 0 && p.viscosity > 0 && p.compressibility > 0 && p.decay > 0 && p.front_velocity > 0))
    throw std::invalid_argument("shoal::analysis: breaching solution needs positive k, mu_f, E, eta and v");
  const double d = p.delta(), a = p.decay * x_hat;
  const double scale = p.dilation * p.stress_drop;
  // Near delta = 1 the closed form loses digits: (e^{-a} - e^{-d a})/(1 - d) = -a e^{-a} (1 + eps a/2 + ...)
  // with eps = 1 - d; the series is used while |eps a| is small.
  const double eps = 1 - d;
  if (std::fabs(eps * a) < 1e-4) {
    const double series = 1 + 0.5 * eps * a + eps * eps * a * a / 6;
    return -d * scale * a * std::exp(-a) * series;
  }
  return d * scale / eps * (std::exp(-a) - std::exp(-d * a));
}

}  // namespace shoal::analysis
