// Particle <-> grid transfer weights (deposition and interpolation use the same
// ones, so the momentum a grain receives is the momentum the fluid gives).
//
// Tensor product of 1D tent kernels on the cell centres: half-width w cells
// (w = 1: cloud-in-cell, i.e. trilinear; w > 1: a smoothed kernel for cells only a
// few grain diameters wide). Weights are normalised to sum to exactly 1 per axis;
// a weight that falls beyond a wall is reflected onto its mirror cell inside (mass
// is reflected back, not lost), one beyond a periodic face wraps. Host-testable.
#pragma once

#include "kernels/kokkos_compat.hpp"

namespace shoal::transfer {

constexpr int kMaxSupport = 8;  // cells per axis: half-width up to 3.5 cells

struct AxisWeights {
  int count = 0;
  int cell[kMaxSupport];
  double weight[kMaxSupport];
};

/// Weights along one axis for a grain at coordinate x: grid origin lo, spacing h,
/// n cells, kernel half-width `width` in cells (>= 1, <= 3.5).
KOKKOS_INLINE_FUNCTION AxisWeights axis_weights(double x, double lo, double h, int n, bool periodic, double width) {
  AxisWeights a;
  const double s = (x - lo) / h - 0.5;  // position in cell-centre units
  const int first = int(ceil(s - width + 1e-12)), last = int(floor(s + width - 1e-12));
  double total = 0;
  for (int c = first; c <= last && a.count < kMaxSupport; ++c) {
    const double w = 1 - fabs(c - s) / width;
    if (w <= 0) continue;
    int target = c;
    if (periodic) {
      target = ((c % n) + n) % n;
    } else {
      // Mirror about the wall (repeatedly, for wide kernels in thin grids).
      for (int guard = 0; guard < 8 && (target < 0 || target >= n); ++guard)
        target = target < 0 ? -1 - target : 2 * n - 1 - target;
      target = clamp(target, 0, n - 1);
    }
    // Merge with an entry for the same cell (mirrored or wrapped weights).
    int slot = -1;
    for (int e = 0; e < a.count; ++e)
      if (a.cell[e] == target) slot = e;
    if (slot < 0) {
      slot = a.count++;
      a.cell[slot] = target;
      a.weight[slot] = 0;
    }
    a.weight[slot] += w;
    total += w;
  }
  for (int e = 0; e < a.count; ++e) a.weight[e] /= total;
  return a;
}

}  // namespace shoal::transfer
