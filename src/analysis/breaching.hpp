// Excess pore pressure ahead of a retreating breaching front (You et al. 2012; the study's
// Sec. VI). In the frame moving with the front, x_hat = x - v t, the excess pore pressure u
// obeys C_v u'' + v u' - beta v s3' = 0 with s3' = eta s0 exp(-eta x_hat) (the unloading of
// the least principal effective stress) and u = 0 at the front and far inside:
//   u(x_hat) = delta beta s0 / (1 - delta) (exp(-eta x_hat) - exp(-delta eta x_hat)),
//   delta = v / (eta C_v), C_v = k / (mu_f E)   (E a compressibility [1/Pa]),
// and at delta = 1 the limit u = -beta s0 eta x_hat exp(-eta x_hat). Negative: suction.
#pragma once

namespace shoal::analysis {

struct BreachingParameters {
  double permeability = 0;     // k [m^2]
  double viscosity = 1e-3;     // mu_f [Pa s]
  double compressibility = 0;  // E = d eps_v / d p' [1/Pa]
  double dilation = 1;         // beta
  double stress_drop = 0;      // s0 [Pa]
  double decay = 0;            // eta [1/m]
  double front_velocity = 0;   // v [m/s]
  double consolidation() const { return permeability / (viscosity * compressibility); }  // C_v [m^2/s]
  double delta() const { return front_velocity / (decay * consolidation()); }
};

/// Excess pore pressure [Pa] at distance x_hat >= 0 [m] from the front.
double breaching_excess_pressure(const BreachingParameters& p, double x_hat);

}  // namespace shoal::analysis
