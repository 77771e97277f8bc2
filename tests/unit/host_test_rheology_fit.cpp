// Rheology fits (analysis::fit_rheology): synthetic data from known parameters plus Gaussian
// noise. Each fit recovers its parameters within 5 standard errors in every one of 200 realisations, and over many noise
// realisations the truth lies within one standard error about 68% of the time (the errors
// are honest, neither inflated nor optimistic).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "analysis/rheology_fit.hpp"

using shoal::analysis::FitOptions;
using shoal::analysis::RheologyData;
using shoal::analysis::RheologyLaw;

namespace {

RheologyData synthetic(RheologyLaw law, const std::vector<double>& truth, const FitOptions& o, double noise,
                       unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, noise);
  std::uniform_real_distribution<double> u(0, 1);
  RheologyData d;
  for (int k = 0; k < 40; ++k) {
    // Rates spread over four decades; a viscous and an inertial branch for mu(K).
    const double s = std::pow(10.0, -4 + 4.0 * (k + 0.5) / 40);
    const double I = law == RheologyLaw::mu_iv ? 0.0 : (law == RheologyLaw::mu_k && k % 2 ? 1e-4 * u(rng) : s * 10);
    const double Iv = law == RheologyLaw::mu_i ? 0.0 : (law == RheologyLaw::mu_k && k % 2 == 0 ? 1e-7 : s);
    d.inertial.push_back(std::min(I, 1.0));
    d.viscous.push_back(Iv);
    d.friction.push_back(shoal::analysis::rheology_value(law, truth, d.inertial.back(), Iv, o) + g(rng));
  }
  if (law == RheologyLaw::mu_i) d.viscous.clear();
  if (law == RheologyLaw::mu_iv) d.inertial.clear();
  return d;
}

void check_recovery(RheologyLaw law, const std::vector<double>& truth, const FitOptions& o, const char* label) {
  const double noise = 0.01;
  int within_one = 0, total = 0;
  const int trials = 200;
  for (int t = 0; t < trials; ++t) {
    const auto data = synthetic(law, truth, o, noise, 100 + unsigned(t));
    const auto fit = shoal::analysis::fit_rheology(law, data, o);
    ASSERT_TRUE(fit.converged) << label << " trial " << t;
    ASSERT_EQ(fit.values.size(), truth.size());
    for (std::size_t k = 0; k < truth.size(); ++k) {
      EXPECT_LT(std::fabs(fit.values[k] - truth[k]), 5 * fit.errors[k] + 1e-12)
          << label << " " << fit.names[k] << " trial " << t;
      within_one += std::fabs(fit.values[k] - truth[k]) <= fit.errors[k];
      ++total;
    }
    if (t == 0) {
      std::printf("[measured] %s fit (noise %.3f): ", label, noise);
      for (std::size_t k = 0; k < truth.size(); ++k)
        std::printf("%s = %.4f +- %.4f (truth %.4f)  ", fit.names[k].c_str(), fit.values[k], fit.errors[k], truth[k]);
      std::printf("R^2 = %.4f\n", fit.r_squared);
    }
  }
  const double coverage = double(within_one) / total;
  std::printf("[measured] %s: truth within one standard error in %.1f%% of %d parameter estimates\n", label,
              100 * coverage, total);
  EXPECT_NEAR(coverage, 0.683, 0.08) << label;
}

}  // namespace

TEST(RheologyFit, MuOfIRecoversJopParameters) {
  // Jop, Forterre & Pouliquen (2006) glass beads.
  check_recovery(RheologyLaw::mu_i, {0.383, 0.643, 0.279}, FitOptions{}, "mu(I)");
}

TEST(RheologyFit, MuOfIvRecoversBoyerParameters) {
  FitOptions o;
  o.phi_m = 0.585;
  check_recovery(RheologyLaw::mu_iv, {0.32, 0.7, 0.005}, o, "mu(I_v)");
}

TEST(RheologyFit, MuOfKRecoversParametersWithAlphaGivenOrFitted) {
  FitOptions o;
  o.alpha = 1.232;
  // The study's values: mu_1 = 0.378, mu_2 = 0.583, sqrt(K_0) = 0.69.
  check_recovery(RheologyLaw::mu_k, {0.378, 0.583, 0.69 * 0.69}, o, "mu(K), alpha given");
  o.fit_alpha = true;
  check_recovery(RheologyLaw::mu_k, {0.378, 0.583, 0.69 * 0.69, 1.232}, o, "mu(K), alpha fitted");
}

TEST(RheologyFit, RejectsTooFewSamplesAndMissingColumns) {
  RheologyData d;
  d.inertial = {0.01, 0.1};
  d.friction = {0.4, 0.5};
  EXPECT_THROW(shoal::analysis::fit_rheology(RheologyLaw::mu_i, d), std::invalid_argument);
  d.inertial = {0.01, 0.1, 0.2, 0.3, 0.4};
  d.friction = {0.4, 0.5, 0.5, 0.5, 0.6};
  EXPECT_THROW(shoal::analysis::fit_rheology(RheologyLaw::mu_k, d), std::invalid_argument);  // no I_v
  EXPECT_THROW(shoal::analysis::rheology_law("mu_x"), std::invalid_argument);
}
