// Transfer weights: partition of unity everywhere (walls and periodic faces
// included), exact trilinear interpolation of linear fields away from walls,
// and the smoothed kernel's spread.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "kernels/transfer/weights.hpp"

namespace {

using shoal::transfer::axis_weights;

TEST(TransferWeights, SumToOneEverywhereIncludingWallsAndWraps) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> pos(0.0, 1.0);
  for (double width : {1.0, 1.5, 2.0, 3.0}) {
    for (bool periodic : {false, true}) {
      for (int n : {1, 2, 3, 8}) {
        if (!periodic && n < 2) continue;
        for (int trial = 0; trial < 200; ++trial) {
          const auto a = axis_weights(pos(rng) * n * 0.1, 0.0, 0.1, n, periodic, width);
          double sum = 0;
          for (int e = 0; e < a.count; ++e) {
            ASSERT_GE(a.cell[e], 0);
            ASSERT_LT(a.cell[e], n);
            ASSERT_GE(a.weight[e], 0.0);
            sum += a.weight[e];
          }
          EXPECT_NEAR(sum, 1.0, 1e-14) << "width " << width << " n " << n << " periodic " << periodic;
        }
      }
    }
  }
}

TEST(TransferWeights, CloudInCellInterpolatesLinearFieldsExactly) {
  const double lo = -0.2, h = 0.05;
  const int n = 20;
  for (double x = lo + 0.5 * h; x < lo + (n - 0.5) * h; x += 0.0137) {
    const auto a = axis_weights(x, lo, h, n, false, 1.0);
    EXPECT_LE(a.count, 2);
    double value = 0;
    for (int e = 0; e < a.count; ++e) value += a.weight[e] * (3.0 + 2.0 * (lo + (a.cell[e] + 0.5) * h));
    EXPECT_NEAR(value, 3.0 + 2.0 * x, 1e-12);
  }
}

TEST(TransferWeights, WideKernelSpreadsOverMoreCellsWithTheSameCentroid) {
  // Away from walls the centroid of the weights is the grain position for any width.
  const double h = 1.0;
  for (double width : {1.0, 2.0, 3.0}) {
    const double x = 10.3;
    const auto a = axis_weights(x, 0.0, h, 30, false, width);
    double centroid = 0;
    for (int e = 0; e < a.count; ++e) centroid += a.weight[e] * (a.cell[e] + 0.5);
    EXPECT_NEAR(centroid, x, 1e-12) << width;
    EXPECT_EQ(a.count, int(2 * width));
  }
}

TEST(TransferWeights, WeightBeyondAWallIsReflectedInside) {
  // A grain a quarter cell from the wall: all of its weight stays in the first cells.
  const auto a = axis_weights(0.025, 0.0, 0.1, 10, false, 1.0);
  ASSERT_EQ(a.count, 1);
  EXPECT_EQ(a.cell[0], 0);
  EXPECT_DOUBLE_EQ(a.weight[0], 1.0);
  const auto p = axis_weights(0.025, 0.0, 0.1, 10, true, 1.0);  // periodic: wraps to the last cell
  ASSERT_EQ(p.count, 2);
  double last = 0;
  for (int e = 0; e < p.count; ++e)
    if (p.cell[e] == 9) last = p.weight[e];
  EXPECT_NEAR(last, 0.25, 1e-12);
}

}  // namespace
