// Re-rowing of every per-grain array: reordering by cell, the preparation's trim, a restart
// putting grains back in the rows of its checkpoint (and, in a distributed run, migration).
#pragma once

#include <Kokkos_Core.hpp>

namespace shoal::dem {

/// to(first + k, c...) = from(rows(k), c...) for the k rows listed, Views of rank 1 to 3 (a
/// permutation or selection into a new array, or a distributed build's staying grains into the
/// rows of the new arrays).
template <class ExecSpace, class View, class Rows>
void gather_rows(const ExecSpace& space, const View& from, const Rows& rows, const View& to, int first) {
  const int n = static_cast<int>(rows.extent(0));
  const int e1 = static_cast<int>(from.extent(1)), e2 = static_cast<int>(from.extent(2));
  Kokkos::parallel_for(
      "shoal::dem::gather_rows", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        // Everything is captured up here: CUDA lambdas may not first-capture inside `if constexpr`.
        const auto& src = from;
        const auto& dst = to;
        const int i = rows(k), j = first + k, n1 = e1, n2 = e2;
        if constexpr (View::rank == 1) {
          dst(j) = src(i);
        } else if constexpr (View::rank == 2) {
          for (int a = 0; a < n1; ++a) dst(j, a) = src(i, a);
        } else {
          for (int a = 0; a < n1; ++a)
            for (int b = 0; b < n2; ++b) dst(j, a, b) = src(i, a, b);
        }
      });
}

/// v(k, ...) <- v(perm(k), ...) for Views of rank 1 to 3, k < perm.extent(0) (a free function:
/// CUDA forbids device lambdas in generic lambdas and private members).
template <class ExecSpace, class View, class Perm>
void permute_rows(const ExecSpace& space, View& v, const Perm& perm) {
  View out;  // fewer rows than v: a selection
  if constexpr (View::rank_dynamic == 1) {
    out = View(v.label(), perm.extent(0));
  } else {
    static_assert(View::rank_dynamic == 2, "permute_rows: up to two run-time extents");
    out = View(v.label(), perm.extent(0), v.extent(1));
  }
  gather_rows(space, v, perm, out, 0);
  v = out;
}

}  // namespace shoal::dem
