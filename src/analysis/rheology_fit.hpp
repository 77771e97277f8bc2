// Rheology fits by nonlinear least squares (Eigen's Levenberg-Marquardt):
//   mu_i   mu(I)   = mu_s + (mu_2 - mu_s) / (1 + I_0/I)                      (Jop et al. 2006)
//   mu_iv  mu(I_v) = mu_1 + (mu_2 - mu_1) / (1 + I_0/I_v) + I_v + 2.5 phi_m sqrt(I_v)
//                                                                (Boyer et al. 2011; phi_m given)
//   mu_k   mu(K)   = mu_1 + (mu_2 - mu_1) K / (K + K_0), K = I_v + alpha I^2 (Trulsson et al. 2012;
//                                                                alpha given or fitted)
// Scale parameters (I_0, K_0, alpha) are fitted through their logarithms (they stay positive);
// standard errors from the covariance s^2 (J^T J)^-1 at the optimum, s^2 = SSR/(n - p).
#pragma once

#include <string>
#include <vector>

namespace shoal::analysis {

enum class RheologyLaw { mu_i, mu_iv, mu_k };
RheologyLaw rheology_law(const std::string& name);  // "mu_i" | "mu_iv" | "mu_k"

struct RheologyData {
  std::vector<double> inertial, viscous, friction;  // I, I_v, mu per sample (unused ones may be empty)
};

struct RheologyFit {
  std::string law;
  std::vector<std::string> names;
  std::vector<double> values, errors;
  double r_squared = 0, rms = 0;
  int samples = 0, iterations = 0;
  bool converged = false;
  double value(const std::string& name) const;
  double error(const std::string& name) const;
};

struct FitOptions {
  double alpha = 1.232;     // mu_k: K = I_v + alpha I^2
  bool fit_alpha = false;   // mu_k: fit alpha too
  double phi_m = 0.585;     // mu_iv: Boyer's phi_m
};

RheologyFit fit_rheology(RheologyLaw law, const RheologyData& data, const FitOptions& options = {});
/// The law at one sample with parameters in the order of RheologyFit::names.
double rheology_value(RheologyLaw law, const std::vector<double>& params, double inertial, double viscous,
                      const FitOptions& options = {});

}  // namespace shoal::analysis
