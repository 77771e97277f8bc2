#include "analysis/rheology_fit.hpp"

#include <Eigen/Dense>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>
#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace shoal::analysis {

RheologyLaw rheology_law(const std::string& name) {
  if (name == "mu_i") return RheologyLaw::mu_i;
  if (name == "mu_iv") return RheologyLaw::mu_iv;
  if (name == "mu_k") return RheologyLaw::mu_k;
  throw std::invalid_argument("shoal::analysis: unknown rheology law '" + name + "' (mu_i, mu_iv, mu_k)");
}

double RheologyFit::value(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return values[k];
  throw std::out_of_range("shoal::analysis: the fit has no parameter " + name);
}
double RheologyFit::error(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return errors[k];
  throw std::out_of_range("shoal::analysis: the fit has no parameter " + name);
}

namespace {

std::vector<std::string> parameter_names(RheologyLaw law, const FitOptions& o) {
  switch (law) {
    case RheologyLaw::mu_i: return {"mu_s", "mu_2", "I_0"};
    case RheologyLaw::mu_iv: return {"mu_1", "mu_2", "I_0"};
    case RheologyLaw::mu_k:
      if (o.fit_alpha) return {"mu_1", "mu_2", "K_0", "alpha"};
      return {"mu_1", "mu_2", "K_0"};
  }
  return {};
}

// Internal parameters: the scale parameters as logarithms.
double law_internal(RheologyLaw law, const Eigen::VectorXd& q, double I, double Iv, const FitOptions& o) {
  const double a = q(0), b = q(1), scale = std::exp(q(2));
  switch (law) {
    case RheologyLaw::mu_i: return a + (b - a) / (1 + scale / I);
    case RheologyLaw::mu_iv: return a + (b - a) / (1 + scale / Iv) + Iv + 2.5 * o.phi_m * std::sqrt(Iv);
    case RheologyLaw::mu_k: {
      const double alpha = q.size() > 3 ? std::exp(q(3)) : o.alpha;
      const double K = Iv + alpha * I * I;
      return a + (b - a) * K / (K + scale);
    }
  }
  return 0;
}

struct Residuals {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  RheologyLaw law;
  const RheologyData* data;
  FitOptions options;
  int p, n;
  int inputs() const { return p; }
  int values() const { return n; }
  int operator()(const Eigen::VectorXd& q, Eigen::VectorXd& r) const {
    for (int k = 0; k < n; ++k) {
      const auto uk = std::size_t(k);
      const double I = data->inertial.empty() ? 0.0 : data->inertial[uk];
      const double Iv = data->viscous.empty() ? 0.0 : data->viscous[uk];
      r(k) = law_internal(law, q, I, Iv, options) - data->friction[uk];
    }
    return 0;
  }
};

}  // namespace

double rheology_value(RheologyLaw law, const std::vector<double>& params, double inertial, double viscous,
                      const FitOptions& options) {
  Eigen::VectorXd q(params.size());
  for (std::size_t k = 0; k < params.size(); ++k) q(long(k)) = k >= 2 ? std::log(params[k]) : params[k];
  return law_internal(law, q, inertial, viscous, options);
}

RheologyFit fit_rheology(RheologyLaw law, const RheologyData& data, const FitOptions& options) {
  RheologyFit fit;
  fit.law = law == RheologyLaw::mu_i ? "mu_i" : (law == RheologyLaw::mu_iv ? "mu_iv" : "mu_k");
  fit.names = parameter_names(law, options);
  const int p = int(fit.names.size()), n = int(data.friction.size());
  const bool need_i = law != RheologyLaw::mu_iv, need_iv = law != RheologyLaw::mu_i;
  if ((need_i && data.inertial.size() != data.friction.size()) ||
      (need_iv && data.viscous.size() != data.friction.size()))
    throw std::invalid_argument("shoal::analysis: the " + fit.law + " fit needs I" +
                                std::string(need_iv ? ", I_v" : "") + " and mu for every sample");
  if (n <= p) throw std::invalid_argument("shoal::analysis: a fit of " + std::to_string(p) +
                                          " parameters needs more than " + std::to_string(p) + " samples");
  fit.samples = n;
  // Start: the friction's range, the scale at the median of the rate variable.
  std::vector<double> rate(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const auto uk = std::size_t(k);
    rate[uk] = law == RheologyLaw::mu_i    ? data.inertial[uk]
               : law == RheologyLaw::mu_iv ? data.viscous[uk]
                                           : data.viscous[uk] + options.alpha * data.inertial[uk] * data.inertial[uk];
  }
  std::vector<double> sorted = rate;
  std::sort(sorted.begin(), sorted.end());
  const double median = std::max(sorted[sorted.size() / 2], 1e-12);
  const auto [lo, hi] = std::minmax_element(data.friction.begin(), data.friction.end());
  Eigen::VectorXd q(p);
  q(0) = *lo;
  q(1) = *hi + 0.1 * (*hi - *lo) + 1e-3;
  q(2) = std::log(median);
  if (p > 3) q(3) = std::log(options.alpha);

  Residuals f{law, &data, options, p, n};
  Eigen::NumericalDiff<Residuals> diff(f);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Residuals>> lm(diff);
  lm.parameters.xtol = 1e-12;
  lm.parameters.ftol = 1e-12;
  lm.parameters.maxfev = 20000;
  const auto status = lm.minimize(q);
  fit.iterations = int(lm.iter);
  fit.converged = status == Eigen::LevenbergMarquardtSpace::RelativeReductionTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::RelativeErrorTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::RelativeErrorAndReductionTooSmall ||
                  status == Eigen::LevenbergMarquardtSpace::CosinusTooSmall;

  Eigen::VectorXd r(n);
  f(q, r);
  const double ssr = r.squaredNorm();
  double mean = 0, sst = 0;
  for (double m : data.friction) mean += m / n;
  for (double m : data.friction) sst += (m - mean) * (m - mean);
  fit.r_squared = sst > 0 ? 1 - ssr / sst : 0.0;
  fit.rms = std::sqrt(ssr / n);
  // Covariance of the internal parameters, then to the reported ones (d exp(q) = exp(q) dq).
  Eigen::MatrixXd J(n, p);
  diff.df(q, J);
  const double s2 = ssr / (n - p);
  const Eigen::MatrixXd cov = s2 * (J.transpose() * J).completeOrthogonalDecomposition().pseudoInverse();
  for (int k = 0; k < p; ++k) {
    const bool scale = k >= 2;
    const double value = scale ? std::exp(q(k)) : q(k);
    const double sd = std::sqrt(std::max(0.0, cov(k, k)));
    fit.values.push_back(value);
    fit.errors.push_back(scale ? value * sd : sd);
  }
  return fit;
}

}  // namespace shoal::analysis
