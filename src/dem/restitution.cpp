#include "dem/restitution.hpp"

#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <tuple>

namespace shoal::dem {

namespace {

// Scaled normal impact: y'' = -f(y) - gamma sqrt(m S(y)) y', y(0) = 0, y'(0) = 1,
// with the same no-attraction rule as the kernel (total force clipped at zero).
double acceleration(contact::Model model, double gamma, bool attract, double y, double v) {
  // Hertz's force vanishes at y = 0 and has no root below. The linear law needs no cut: its
  // dashpot pushes from the first touch (y = 0, approaching), and it continues smoothly past the
  // end, so the stages of the step that ends the contact see the true force.
  if (model == contact::Model::hertz_mindlin && y <= 0) return 0.0;
  double f, s;
  if (model == contact::Model::hertz_mindlin) {
    f = y * std::sqrt(y);
    s = 1.5 * std::sqrt(y);
  } else {
    f = y;
    s = 1.0;
  }
  const double total = f + gamma * std::sqrt(s) * v;
  return attract ? -total : -std::max(0.0, total);
}

}  // namespace

double realised_restitution(contact::Model model, double gamma, bool allow_attraction) {
  // RK4 at a fixed small step; the contact lasts about 3.2 scaled time units.
  const double h = 2e-4;
  double y = 0, v = 1;
  auto rk4 = [&](double y0, double v0, double dt, double& y1, double& v1) {
    const double k1y = v0, k1v = acceleration(model, gamma, allow_attraction, y0, v0);
    const double k2y = v0 + 0.5 * dt * k1v, k2v = acceleration(model, gamma, allow_attraction, y0 + 0.5 * dt * k1y, k2y);
    const double k3y = v0 + 0.5 * dt * k2v, k3v = acceleration(model, gamma, allow_attraction, y0 + 0.5 * dt * k2y, k3y);
    const double k4y = v0 + dt * k3v, k4v = acceleration(model, gamma, allow_attraction, y0 + dt * k3y, k4y);
    y1 = y0 + dt / 6 * (k1y + 2 * k2y + 2 * k3y + k4y);
    v1 = v0 + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
  };
  for (int step = 0; step < 10000000; ++step) {
    double y_next, v_next;
    rk4(y, v, h, y_next, v_next);
    if (step > 0 && (y_next <= 0 || (v_next < 0 && acceleration(model, gamma, allow_attraction, y_next, v_next) == 0.0))) {
      if (allow_attraction) {
        // The attracting linear dashpot still pulls at y = 0, where the force drops to zero: a
        // step across that jump errs by ~h gamma e, so the last step ends on y = 0 instead.
        double lo = 0, hi = h;
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          rk4(y, v, mid, y_next, v_next);
          (y_next <= 0 ? hi : lo) = mid;
        }
        rk4(y, v, hi, y_next, v_next);
      }
      return -v_next;
    }
    y = y_next;
    v = v_next;
  }
  return 0.0;
}

double damping_gamma_exact(contact::Model model, double restitution, bool allow_attraction) {
  if (!(restitution > 0 && restitution <= 1))
    throw std::invalid_argument("shoal::dem: restitution must be in (0, 1]");
  if (restitution == 1.0) return 0.0;
  // Each inversion integrates the impact ~60 times; scenes ask for the same few values often.
  static std::mutex cache_mutex;
  static std::map<std::tuple<int, double, bool>, double> cache;
  const auto key = std::make_tuple(static_cast<int>(model), restitution, allow_attraction);
  {
    std::lock_guard<std::mutex> lock(cache_mutex);
    if (auto it = cache.find(key); it != cache.end()) return it->second;
  }
  double lo = 0.0, hi = 1.0;
  while (realised_restitution(model, hi, allow_attraction) > restitution) hi *= 2;
  for (int it = 0; it < 60 && hi - lo > 1e-12 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (realised_restitution(model, mid, allow_attraction) > restitution ? lo : hi) = mid;
  }
  const double gamma = 0.5 * (lo + hi);
  std::lock_guard<std::mutex> lock(cache_mutex);
  cache[key] = gamma;
  return gamma;
}

double damping_gamma_mfix(contact::Model model, double restitution) {
  const double l = std::fabs(std::log(restitution));
  const double linear = 2.0 * l / std::sqrt(M_PI * M_PI + l * l);
  // MFiX applies the linear-spring formula to k_n of Hertz: in terms of S_n = 1.5 k_n sqrt(delta).
  return model == contact::Model::hertz_mindlin ? linear / std::sqrt(1.5) : linear;
}

double damping_gamma_tsuji(contact::Model model, double restitution) {
  const double l = std::fabs(std::log(restitution));
  const double beta = l / std::sqrt(l * l + M_PI * M_PI);
  return model == contact::Model::hertz_mindlin ? 2.0 * std::sqrt(5.0 / 6.0) * beta
                                                : 2.0 * beta;
}

double damping_gamma(const std::string& rule, contact::Model model, double restitution) {
  if (rule == "exact") return damping_gamma_exact(model, restitution);
  if (rule == "mfix") return damping_gamma_mfix(model, restitution);
  if (rule == "tsuji") return damping_gamma_tsuji(model, restitution);
  throw std::invalid_argument("shoal::dem: unknown damping rule " + rule);
}

}  // namespace shoal::dem
