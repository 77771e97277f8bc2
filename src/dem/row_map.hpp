// Re-rowing of every per-grain array: reordering by cell, the preparation's trim, a restart
// putting grains back in the rows of its checkpoint (and, in a distributed run, migration).
#pragma once

#include <Kokkos_Core.hpp>

namespace shoal::dem {

/// v(k, ...) <- v(perm(k), ...) for Views of rank 1 to 3, k < perm.extent(0) (a free function:
/// CUDA forbids device lambdas in generic lambdas and private members).
template <class ExecSpace, class View, class Perm>
void permute_rows(const ExecSpace& space, View& v, const Perm& perm) {
  const int n = static_cast<int>(perm.extent(0));  // fewer rows than v: a selection
  View out;
  if constexpr (View::rank_dynamic == 1) {
    out = View(v.label(), perm.extent(0));
  } else {
    static_assert(View::rank_dynamic == 2, "permute_rows: up to two run-time extents");
    out = View(v.label(), perm.extent(0), v.extent(1));
  }
  const int e1 = static_cast<int>(v.extent(1)), e2 = static_cast<int>(v.extent(2));
  auto src = v;
  Kokkos::parallel_for(
      "shoal::dem::reorder", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        // Everything is captured up here: CUDA lambdas may not first-capture inside `if constexpr`.
        const int from = perm(k);
        const auto& to_view = out;
        const auto& from_view = src;
        const int n1 = e1, n2 = e2;
        if constexpr (View::rank == 1) {
          to_view(k) = from_view(from);
        } else if constexpr (View::rank == 2) {
          for (int a = 0; a < n1; ++a) to_view(k, a) = from_view(from, a);
        } else {
          for (int a = 0; a < n1; ++a)
            for (int b = 0; b < n2; ++b) to_view(k, a, b) = from_view(from, a, b);
        }
      });
  v = out;
}

}  // namespace shoal::dem
