// The kernels of a distributed run's grain exchange (DemSystem's distribution.cpp): grain rows
// packed into and unpacked from flat buffers, a row's live contact springs by partner id, the
// destinations of each grain. Free functions: CUDA forbids device lambdas in private members.
#pragma once

#include <cstdint>

#include <Kokkos_Core.hpp>

#include "dem/box.hpp"
#include "dem/row_map.hpp"
#include "dem/neighbor_list.hpp"

namespace shoal::dem {

/// Values per row of a per-grain View (rank 1 to 3).
template <class View>
int row_width(const View& v) {
  if constexpr (View::rank == 1) return 1;
  else if constexpr (View::rank == 2) return static_cast<int>(v.extent(1));
  else return static_cast<int>(v.extent(1) * v.extent(2));
}

/// buf(k stride + offset + c) = v(rows(k), c...) for the k rows listed.
template <class ExecSpace, class View, class Rows, class Buffer>
void pack_rows(const ExecSpace& space, const View& v, const Rows& rows, const Buffer& buf, int stride, int offset) {
  const int n = static_cast<int>(rows.extent(0));
  const int e1 = static_cast<int>(v.extent(1)), e2 = static_cast<int>(v.extent(2));
  Kokkos::parallel_for(
      "shoal::dem::pack_rows", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        const auto& from = v;
        const auto& to = buf;
        const int i = rows(k), n1 = e1, n2 = e2;
        const std::size_t at = std::size_t(k) * std::size_t(stride) + std::size_t(offset);
        if constexpr (View::rank == 1) {
          to(at) = static_cast<double>(from(i));
        } else if constexpr (View::rank == 2) {
          for (int a = 0; a < n1; ++a) to(at + std::size_t(a)) = static_cast<double>(from(i, a));
        } else {
          for (int a = 0; a < n1; ++a)
            for (int b = 0; b < n2; ++b) to(at + std::size_t(a * n2 + b)) = static_cast<double>(from(i, a, b));
        }
      });
}

/// v(first + k, c...) = buf(k stride + offset + c) for k < count.
template <class ExecSpace, class View, class Buffer>
void unpack_rows(const ExecSpace& space, const View& v, int first, int count, const Buffer& buf, int stride,
                 int offset) {
  using T = typename View::non_const_value_type;
  const int e1 = static_cast<int>(v.extent(1)), e2 = static_cast<int>(v.extent(2));
  Kokkos::parallel_for(
      "shoal::dem::unpack_rows", Kokkos::RangePolicy<ExecSpace>(space, 0, count), KOKKOS_LAMBDA(int k) {
        const auto& to = v;
        const auto& from = buf;
        const int i = first + k, n1 = e1, n2 = e2;
        const std::size_t at = std::size_t(k) * std::size_t(stride) + std::size_t(offset);
        if constexpr (View::rank == 1) {
          to(i) = static_cast<T>(from(at));
        } else if constexpr (View::rank == 2) {
          for (int a = 0; a < n1; ++a) to(i, a) = static_cast<T>(from(at + std::size_t(a)));
        } else {
          for (int a = 0; a < n1; ++a)
            for (int b = 0; b < n2; ++b) to(i, a, b) = static_cast<T>(from(at + std::size_t(a * n2 + b)));
        }
      });
}

/// Exclusive scan of per-row counts laid out as off(k + 1) = count_k, in place; returns the
/// total.
template <class ExecSpace>
int scan_counts(const ExecSpace& space, const Kokkos::View<int*, typename ExecSpace::memory_space>& off) {
  const int n = static_cast<int>(off.extent(0));
  int total = 0;
  Kokkos::parallel_scan(
      "shoal::dem::scan_counts", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int k, int& sum, bool final) {
        sum += k > 0 ? off(k) : 0;
        if (final) off(k) = sum;
      },
      total);
  return total;
}

/// Contact values carried per live spring: partner id, tangential spring (3), rolling (3).
constexpr int kCarriedWidth = 7;

/// The live springs of the listed rows (row rows(k) of the list): counts(k) and, at
/// offsets(k) (the exclusive scan of counts), kCarriedWidth values each. Returns the total.
template <class ExecSpace, class Rows, class Ids>
int carried_springs(const ExecSpace& space, const NeighborList<ExecSpace>& list, const Ids& id, const Rows& rows,
                    Kokkos::View<int*, typename ExecSpace::memory_space>& offsets,
                    Kokkos::View<double*, typename ExecSpace::memory_space>& values) {
  using memory_space = typename ExecSpace::memory_space;
  const int n = static_cast<int>(rows.extent(0));
  offsets = Kokkos::View<int*, memory_space>("shoal::dem::carried_offsets", n + 1);
  auto off = offsets;
  auto lo = list.offsets;
  auto nb = list.neighbors;
  const int listed = static_cast<int>(lo.extent(0)) - 1;  // no list yet: no springs
  Kokkos::parallel_for(
      "shoal::dem::carried_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        const int i = rows(k);
        int c = 0;
        if (i >= listed) {
          off(k + 1) = 0;
          return;
        }
        for (int q = lo(i); q < lo(i + 1); ++q) c += neighbor_touching(nb(q)) ? 1 : 0;
        off(k + 1) = c;
      });
  const int total = scan_counts(space, off);
  values = Kokkos::View<double*, memory_space>("shoal::dem::carried_values", std::size_t(total) * kCarriedWidth);
  auto val = values;
  auto hist = list.history;
  auto roll = list.rolling_history;
  const bool rolling = list.rolling && roll.extent(0) == hist.extent(0);
  Kokkos::parallel_for(
      "shoal::dem::carried_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        const int i = rows(k);
        if (i >= listed) return;
        std::size_t at = std::size_t(off(k)) * kCarriedWidth;
        for (int q = lo(i); q < lo(i + 1); ++q) {
          if (!neighbor_touching(nb(q))) continue;
          val(at) = static_cast<double>(id(neighbor_index(nb(q))));
          for (int c = 0; c < 3; ++c) {
            val(at + 1 + std::size_t(c)) = hist(q, c);
            val(at + 4 + std::size_t(c)) = rolling ? roll(q, c) : 0.0f;
          }
          at += kCarriedWidth;
        }
      });
  return total;
}

/// Loads carried springs into a list built without history: entry q of row i whose partner's
/// id appears among row i's carried springs takes that spring and is marked touching.
template <class ExecSpace, class Ids>
void load_carried_springs(const ExecSpace& space, NeighborList<ExecSpace>& list, const Ids& id, int rows,
                          const Kokkos::View<int*, typename ExecSpace::memory_space>& offsets,
                          const Kokkos::View<double*, typename ExecSpace::memory_space>& values) {
  auto lo = list.offsets;
  auto nb = list.neighbors;
  auto hist = list.history;
  auto roll = list.rolling_history;
  const bool rolling = list.rolling && roll.extent(0) == hist.extent(0);
  Kokkos::parallel_for(
      "shoal::dem::carried_load", Kokkos::RangePolicy<ExecSpace>(space, 0, rows), KOKKOS_LAMBDA(int i) {
        for (int q = lo(i); q < lo(i + 1); ++q) {
          const int j = neighbor_index(nb(q));
          const double partner = static_cast<double>(id(j));
          for (int s = offsets(i); s < offsets(i + 1); ++s) {
            const std::size_t at = std::size_t(s) * kCarriedWidth;
            if (values(at) != partner) continue;
            for (int c = 0; c < 3; ++c) {
              hist(q, c) = static_cast<float>(values(at + 1 + std::size_t(c)));
              if (rolling) roll(q, c) = static_cast<float>(values(at + 4 + std::size_t(c)));
            }
            nb(q) = ~j;
            break;
          }
        }
      });
}

}  // namespace shoal::dem
