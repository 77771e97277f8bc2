// Coarse-graining (analysis::CoarseGrainer): conservation of the deposits, the least-squares
// velocity gradient of a uniform shear, and the sphere-slab volume fraction. The stress of a
// settled bed against its overburden is checked in test_energy_statics.cpp (Statics.*).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "analysis/coarse_grain.hpp"
#include "harness/exec_space.hpp"

namespace {

using shoal::test::ExecSpace;
using shoal::test::MemorySpace;
using Grainer = shoal::analysis::CoarseGrainer<ExecSpace>;
using Vec = Kokkos::View<double* [3], MemorySpace>;
using Scalar = Kokkos::View<double*, MemorySpace>;
using Stress = Kokkos::View<double* [6], MemorySpace>;

struct Grains {
  std::vector<double> x, v, r;
  std::size_t size() const { return r.size(); }
};

void to_device(const Grains& g, Vec& x, Vec& v, Scalar& r) {
  const std::size_t n = g.size();
  x = Vec("x", n);
  v = Vec("v", n);
  r = Scalar("r", n);
  auto hx = Kokkos::create_mirror_view(x);
  auto hv = Kokkos::create_mirror_view(v);
  auto hr = Kokkos::create_mirror_view(r);
  for (std::size_t i = 0; i < n; ++i) {
    for (int c = 0; c < 3; ++c) {
      hx(i, c) = g.x[3 * i + std::size_t(c)];
      hv(i, c) = g.v[3 * i + std::size_t(c)];
    }
    hr(i) = g.r[i];
  }
  Kokkos::deep_copy(x, hx);
  Kokkos::deep_copy(v, hv);
  Kokkos::deep_copy(r, hr);
}

/// Random grains in [0, L]^3 (overlaps allowed: only kinematics and volumes are tested).
Grains random_grains(int n, double L, double d, unsigned seed, double gamma_dot, double noise) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  Grains out;
  for (int i = 0; i < n; ++i) {
    const double r = 0.5 * d * (0.8 + 0.4 * u(rng));
    const double x = L * u(rng), y = L * u(rng), z = L * u(rng);
    out.x.insert(out.x.end(), {x, y, z});
    out.v.insert(out.v.end(), {gamma_dot * (y - 0.5 * L) + noise * g(rng), noise * g(rng), noise * g(rng)});
    out.r.push_back(r);
  }
  return out;
}

shoal::analysis::CgSettings cube(double L, int bins, bool periodic) {
  shoal::analysis::CgSettings s;
  s.bins = {bins, bins, bins};
  s.lo = {0, 0, 0};
  s.hi = {L, L, L};
  s.periodic = {periodic, false, periodic};
  s.min_grains = 3;
  return s;
}

}  // namespace

TEST(CoarseGrain, SphereSlabFractionMatchesQuadrature) {
  // Fraction of a unit sphere below z = u by midpoint quadrature of the disc areas.
  for (double u : {-0.9, -0.5, 0.0, 0.3, 0.77}) {
    const int m = 200000;
    double sum = 0;
    for (int k = 0; k < m; ++k) {
      const double z = -1 + (u + 1) * (k + 0.5) / m;
      sum += M_PI * (1 - z * z) * (u + 1) / m;
    }
    EXPECT_NEAR(shoal::analysis::sphere_fraction_below(u), sum / (4.0 / 3.0 * M_PI), 1e-9) << "u = " << u;
  }
  EXPECT_EQ(shoal::analysis::sphere_fraction_below(-2.0), 0.0);
  EXPECT_EQ(shoal::analysis::sphere_fraction_below(1.5), 1.0);
}

TEST(CoarseGrain, DepositsConserveVolumeAndGrains) {
  const double L = 0.02, d = 1e-3;
  const Grains g = random_grains(3000, L, d, 3, 0.0, 0.0);
  Vec x, v;
  Scalar r;
  to_device(g, x, v, r);
  for (bool periodic : {false, true}) {
    Grainer cg(cube(L, 5, periodic));
    cg.compute(x, v, r, Stress(), 2500 * 4.0 / 3.0 * M_PI);
    const double vbin = std::pow(L / 5, 3);
    double solid = 0, grains = 0, expected = 0;
    for (int b = 0; b < cg.bin_count(); ++b) {
      solid += cg.value(b, shoal::analysis::kPhi) * vbin;
      grains += cg.value(b, shoal::analysis::kGrains);
    }
    for (double ri : g.r) expected += 4.0 / 3.0 * M_PI * ri * ri * ri;
    EXPECT_NEAR(solid / expected, 1.0, 1e-12) << "periodic " << periodic;
    EXPECT_NEAR(grains, double(g.size()), 1e-9) << "periodic " << periodic;
  }
}

TEST(CoarseGrain, LeastSquaresRecoversUniformShear) {
  const double L = 0.02, d = 1e-3, gamma_dot = 12.0;
  // 4 d bins (the study's RVE size), ~ 40 grains each.
  for (double noise : {0.0, 0.1 * gamma_dot * d}) {
    const Grains g = random_grains(5000, L, d, 7, gamma_dot, noise);
    Vec x, v;
    Scalar r;
    to_device(g, x, v, r);
    Grainer cg(cube(L, 5, true));
    cg.compute(x, v, r, Stress(), 2500 * 4.0 / 3.0 * M_PI);
    double mean = 0, worst = 0, rate = 0, vol = 0;
    for (int b = 0; b < cg.bin_count(); ++b) {
      const double lxy = cg.value(b, shoal::analysis::kLxy);
      mean += lxy / cg.bin_count();
      worst = std::max(worst, std::fabs(lxy / gamma_dot - 1));
      rate += cg.value(b, shoal::analysis::kDeviatoricRate) / cg.bin_count();
      vol = std::max(vol, std::fabs(cg.value(b, shoal::analysis::kVolumetricRate)));
    }
    std::printf("[measured] uniform shear, velocity noise %.2g gamma_dot d: mean L_xy/gamma_dot - 1 = %.2e, "
                "worst bin %.2e, mean deviatoric rate/gamma_dot - 1 = %.2e, max |tr D|/gamma_dot = %.2e\n",
                noise / (gamma_dot * d), mean / gamma_dot - 1, worst, rate / gamma_dot - 1, vol / gamma_dot);
    if (noise == 0) {
      EXPECT_LT(worst, 1e-9);  // an exactly linear field is fitted exactly
      EXPECT_NEAR(rate / gamma_dot, 1.0, 1e-9);
    } else {
      EXPECT_NEAR(mean / gamma_dot, 1.0, 0.02);  // within 2%
      EXPECT_LT(worst, 0.1);
      EXPECT_NEAR(rate / gamma_dot, 1.0, 0.05);  // |D'| gathers the noise's other components too
    }
  }
}
