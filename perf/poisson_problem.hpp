// The pressure benchmarks' operator (perf_poisson, perf_pressure_mpi): walls on every face,
// eps between 0.4 and 1 on the faces of an n^3 grid of unit side, and a smooth right-hand side
// with a little deterministic noise.
#pragma once

#include <cmath>

#include "cfd/poisson.hpp"
#include "kernels/kokkos_compat.hpp"

namespace shoal::perf {

/// Fills the solver's face coefficients (it must have n^3 cells, spacing 1/n, no periodic axis);
/// the caller runs update_coefficients().
template <class Solver>
void fill_wall_operator(Solver& solver, int n) {
  const double h = 1.0 / n;
  for (int axis = 0; axis < 3; ++axis) {
    auto b = Kokkos::create_mirror_view(solver.coefficient(axis));
    for (int i = 0; i < int(b.extent(0)); ++i)
      for (int j = 0; j < int(b.extent(1)); ++j)
        for (int k = 0; k < int(b.extent(2)); ++k) {
          const int idx[3] = {i, j, k};
          if (idx[axis] == 0 || idx[axis] == n) {
            b(i, j, k) = 0;
            continue;
          }
          const double x = (i + (axis == 0 ? 0 : 0.5)) * h, y = (j + (axis == 1 ? 0 : 0.5)) * h,
                       z = (k + (axis == 2 ? 0 : 0.5)) * h;
          const double eps =
              0.7 + 0.3 * std::sin(2 * shoal::pi * x) * std::cos(3 * shoal::pi * y) * std::sin(shoal::pi * z + 0.3);
          b(i, j, k) = eps / (h * h);
        }
    Kokkos::deep_copy(solver.coefficient(axis), b);
  }
}

/// The right-hand side on the n^3 cells.
template <class Field>
void fill_right_hand_side(const Field& rhs, int n) {
  const double h = 1.0 / n;
  auto hr = Kokkos::create_mirror_view(rhs);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k)
        hr(i, j, k) = std::cos(shoal::pi * (i + 0.5) * h) * std::cos(shoal::pi * (j + 0.5) * h) *
                          std::cos(shoal::pi * (k + 0.5) * h) +
                      0.1 * std::sin(12.9898 * i + 78.233 * j + 37.719 * k);
  Kokkos::deep_copy(rhs, hr);
}

}  // namespace shoal::perf
