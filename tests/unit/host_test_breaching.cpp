// The analytic breaching pore pressure (analysis::breaching_excess_pressure) against a direct
// numerical solution of its boundary-value problem: C_v u'' + v u' = beta v eta s0 exp(-eta x)
// on [0, X] with u(0) = u(X) = 0 (X far inside the bank), second-order finite differences and a
// tridiagonal (Thomas) solve written here, independent of the code under test.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "analysis/breaching.hpp"

namespace {

using shoal::analysis::BreachingParameters;

/// Largest |u_numerical - u_analytic| / max|u_analytic| on a grid of m intervals.
double bvp_error(const BreachingParameters& p, int m) {
  const double cv = p.consolidation(), v = p.front_velocity, eta = p.decay;
  const double X = 40.0 / std::min(eta, p.delta() * eta);
  const double h = X / m;
  // Interior unknowns 1..m-1: a u_{i-1} + b u_i + c u_{i+1} = f_i.
  const int n = m - 1;
  std::vector<double> a(n), b(n), c(n), f(n);
  for (int k = 0; k < n; ++k) {
    const double x = (k + 1) * h;
    a[k] = cv / (h * h) - v / (2 * h);
    b[k] = -2 * cv / (h * h);
    c[k] = cv / (h * h) + v / (2 * h);
    f[k] = p.dilation * v * eta * p.stress_drop * std::exp(-eta * x);
  }
  for (int k = 1; k < n; ++k) {  // forward elimination
    const double w = a[k] / b[k - 1];
    b[k] -= w * c[k - 1];
    f[k] -= w * f[k - 1];
  }
  std::vector<double> u(n);
  u[n - 1] = f[n - 1] / b[n - 1];
  for (int k = n - 2; k >= 0; --k) u[k] = (f[k] - c[k] * u[k + 1]) / b[k];
  double err = 0, scale = 0;
  for (int k = 0; k < n; ++k) {
    const double exact = shoal::analysis::breaching_excess_pressure(p, (k + 1) * h);
    err = std::max(err, std::fabs(u[k] - exact));
    scale = std::max(scale, std::fabs(exact));
  }
  return err / scale;
}

BreachingParameters study_like(double delta) {
  // E and beta of the study's triaxial test; k of a 1 mm bed; eta ~ 1/(5 d).
  BreachingParameters p;
  p.permeability = 1e-9;
  p.viscosity = 1e-3;
  p.compressibility = 1.36e-6;
  p.dilation = 2.13;
  p.stress_drop = 500;
  p.decay = 200;
  p.front_velocity = delta * p.decay * p.consolidation();
  return p;
}

}  // namespace

TEST(Breaching, MatchesNumericalSolutionAndConvergesAtSecondOrder) {
  for (double delta : {0.2, 0.7, 1.5, 4.0}) {
    const auto p = study_like(delta);
    const double e1 = bvp_error(p, 8000), e2 = bvp_error(p, 16000);
    std::printf("[measured] breaching delta = %.2f: FD error %.2e (8000 intervals), %.2e (16000), order %.2f\n", delta,
                e1, e2, std::log2(e1 / e2));
    EXPECT_LT(e2, 2e-5) << "delta " << delta;
    EXPECT_NEAR(std::log2(e1 / e2), 2.0, 0.2) << "delta " << delta;
  }
}

TEST(Breaching, DeltaOneLimitIsContinuousAndNegative) {
  const auto p = study_like(1.0);
  const double eta = p.decay, s = p.dilation * p.stress_drop;
  for (double x : {0.001, 0.005, 0.02}) {
    const double limit = -s * eta * x * std::exp(-eta * x);
    EXPECT_NEAR(shoal::analysis::breaching_excess_pressure(p, x), limit, 1e-9 * std::fabs(limit));
    for (double d : {1 - 1e-3, 1 + 1e-3})
      EXPECT_NEAR(shoal::analysis::breaching_excess_pressure(study_like(d), x), limit, 2e-3 * std::fabs(limit));
    EXPECT_LT(shoal::analysis::breaching_excess_pressure(p, x), 0.0);  // dilation: suction
  }
  EXPECT_NEAR(bvp_error(p, 4000), 0.0, 1e-4);
  EXPECT_EQ(shoal::analysis::breaching_excess_pressure(p, 0.0), 0.0);
}
