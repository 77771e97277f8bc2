// Loops over the cells of an n0 x n1 x n2 block for the grid kernels.
// On host backends a parallel loop over (i, j) rows with the k loop inside, so the
// innermost, contiguous index runs in a plain loop the compiler can strength-reduce
// and vectorise (an MDRangePolicy tile iteration costs ~2x for these stencils on
// OpenMP); on device backends an MDRangePolicy over the cells (coalesced along k).
#pragma once

#include <Kokkos_Core.hpp>

#include <type_traits>

namespace shoal::cfd {

template <class ExecSpace>
constexpr bool runs_on_host() {
  return Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename ExecSpace::memory_space>::accessible;
}

/// Blocks smaller than this run inline on the calling host thread: a parallel
/// launch and its barrier cost more than the work (coarse multigrid levels).
constexpr long inline_cells = 2048;

/// f(i, j, k) for every cell.
template <class ExecSpace, class F>
void for_cells(const char* name, const ExecSpace& space, int n0, int n1, int n2, const F& f) {
  if (n0 <= 0 || n1 <= 0 || n2 <= 0) return;
  if constexpr (runs_on_host<ExecSpace>()) {
    if (long(n0) * n1 * n2 < inline_cells) {
      space.fence();
      for (int i = 0; i < n0; ++i)
        for (int j = 0; j < n1; ++j)
          for (int k = 0; k < n2; ++k) f(i, j, k);
      return;
    }
    Kokkos::parallel_for(
        name, Kokkos::RangePolicy<ExecSpace>(space, 0, n0 * n1), KOKKOS_LAMBDA(const int row) {
          const int i = row / n1, j = row - (row / n1) * n1;
          for (int k = 0; k < n2; ++k) f(i, j, k);
        });
  } else {
    Kokkos::parallel_for(name, Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space, {0, 0, 0}, {n0, n1, n2}), f);
  }
}

/// f(row) for row in [0, rows) of a block of `cells` cells (host kernels that walk
/// their rows themselves).
template <class ExecSpace, class F>
void for_rows(const char* name, const ExecSpace& space, int rows, long cells, const F& f) {
  if (rows <= 0) return;
  if constexpr (runs_on_host<ExecSpace>()) {
    if (cells < inline_cells) {
      space.fence();
      for (int row = 0; row < rows; ++row) f(row);
      return;
    }
  }
  Kokkos::parallel_for(name, Kokkos::RangePolicy<ExecSpace>(space, 0, rows), f);
}

/// Host backends: sum over the (i, j) rows of an n0 x n1 block of f(i, j, line), the row
/// adding into `line` (kernels that walk their rows' k themselves); `cells`: the cells the
/// pass touches (under inline_cells it runs on the calling thread, as for_rows does).
template <class ExecSpace, class F>
double reduce_rows(const char* name, const ExecSpace& space, int n0, int n1, long cells, const F& f) {
  static_assert(runs_on_host<ExecSpace>(), "reduce_rows is for host backends");
  double sum = 0;
  if (n0 <= 0 || n1 <= 0) return sum;
  if (cells < inline_cells) {
    space.fence();
    for (int i = 0; i < n0; ++i)
      for (int j = 0; j < n1; ++j) {
        double line = 0;
        f(i, j, line);
        sum += line;
      }
    return sum;
  }
  Kokkos::parallel_reduce(
      name, Kokkos::RangePolicy<ExecSpace>(space, 0, n0 * n1),
      [=](const int row, double& acc) {
        const int i = row / n1, j = row - (row / n1) * n1;
        double line = 0;
        f(i, j, line);
        acc += line;
      },
      sum);
  return sum;
}

/// Sum over every cell of f(i, j, k, acc).
template <class ExecSpace, class F>
double reduce_cells(const char* name, const ExecSpace& space, int n0, int n1, int n2, const F& f) {
  double sum = 0;
  if (n0 <= 0 || n1 <= 0 || n2 <= 0) return sum;
  if constexpr (runs_on_host<ExecSpace>()) {
    if (long(n0) * n1 * n2 < inline_cells) {
      space.fence();
      for (int i = 0; i < n0; ++i)
        for (int j = 0; j < n1; ++j) {
          double line = 0;
          for (int k = 0; k < n2; ++k) f(i, j, k, line);
          sum += line;
        }
      return sum;
    }
    Kokkos::parallel_reduce(
        name, Kokkos::RangePolicy<ExecSpace>(space, 0, n0 * n1),
        KOKKOS_LAMBDA(const int row, double& acc) {
          const int i = row / n1, j = row - (row / n1) * n1;
          double line = 0;
          for (int k = 0; k < n2; ++k) f(i, j, k, line);
          acc += line;
        },
        sum);
  } else {
    Kokkos::parallel_reduce(name, Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space, {0, 0, 0}, {n0, n1, n2}),
                            f, sum);
  }
  return sum;
}

}  // namespace shoal::cfd
