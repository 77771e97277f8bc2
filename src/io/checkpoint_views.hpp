// Checkpoint arrays <-> Kokkos views: layout-independent copies (row-major flat host arrays)
// for views of rank 1 to 3 in any memory space. The bridge between io::Checkpoint, which knows
// no Kokkos, and the solvers' device state. Host-side, restart-time only.
#pragma once

#include <Kokkos_Core.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace shoal::io {

// Layout-independent copies between Kokkos views and flat host arrays (row-major).
template <class View>
inline std::vector<double> flat_reals(const View& v) {
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
  std::vector<double> out;
  out.reserve(h.size());
  if constexpr (View::rank == 1) {
    for (std::size_t i = 0; i < h.extent(0); ++i) out.push_back(double(h(i)));
  } else if constexpr (View::rank == 2) {
    for (std::size_t i = 0; i < h.extent(0); ++i)
      for (std::size_t j = 0; j < h.extent(1); ++j) out.push_back(double(h(i, j)));
  } else {
    for (std::size_t i = 0; i < h.extent(0); ++i)
      for (std::size_t j = 0; j < h.extent(1); ++j)
        for (std::size_t k = 0; k < h.extent(2); ++k) out.push_back(double(h(i, j, k)));
  }
  return out;
}
template <class View, class T>
inline void fill_from(const View& v, const std::vector<T>& data, const std::string& key) {
  if (data.size() != v.size()) throw std::runtime_error("shoal::io: checkpoint array '" + key + "' has the wrong size");
  auto h = Kokkos::create_mirror_view(v);
  std::size_t n = 0;
  using value = typename View::non_const_value_type;
  if constexpr (View::rank == 1) {
    for (std::size_t i = 0; i < h.extent(0); ++i) h(i) = value(data[n++]);
  } else if constexpr (View::rank == 2) {
    for (std::size_t i = 0; i < h.extent(0); ++i)
      for (std::size_t j = 0; j < h.extent(1); ++j) h(i, j) = value(data[n++]);
  } else {
    for (std::size_t i = 0; i < h.extent(0); ++i)
      for (std::size_t j = 0; j < h.extent(1); ++j)
        for (std::size_t k = 0; k < h.extent(2); ++k) h(i, j, k) = value(data[n++]);
  }
  Kokkos::deep_copy(v, h);
}
template <class View>
inline std::vector<std::int64_t> flat_ints(const View& v) {
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
  std::vector<std::int64_t> out(h.extent(0));
  for (std::size_t i = 0; i < h.extent(0); ++i) out[i] = std::int64_t(h(i));
  return out;
}

}  // namespace shoal::io
