// BLAS-1 on contiguous fields for the Krylov solver: Kokkos Kernels when the
// build found it (SHOAL_HAVE_KOKKOS_KERNELS), plain Kokkos reductions otherwise
// (a user's own Kokkos without Kernels still builds shoal).
#pragma once

#include <Kokkos_Core.hpp>

#ifdef SHOAL_HAVE_KOKKOS_KERNELS
#include <KokkosBlas1_axpby.hpp>
#include <KokkosBlas1_dot.hpp>
#endif

namespace shoal::cfd::blas {

template <class Flat>
double dot(const Flat& a, const Flat& b) {
#ifdef SHOAL_HAVE_KOKKOS_KERNELS
  return KokkosBlas::dot(a, b);
#else
  using Space = typename Flat::execution_space;
  double sum = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::dot", Kokkos::RangePolicy<Space>(0, a.extent(0)),
      KOKKOS_LAMBDA(const int i, double& acc) { acc += a(i) * b(i); }, sum);
  return sum;
#endif
}

/// y = alpha x + beta y
template <class Flat>
void axpby(double alpha, const Flat& x, double beta, const Flat& y) {
#ifdef SHOAL_HAVE_KOKKOS_KERNELS
  KokkosBlas::axpby(alpha, x, beta, y);
#else
  using Space = typename Flat::execution_space;
  Kokkos::parallel_for(
      "shoal::cfd::axpby", Kokkos::RangePolicy<Space>(0, x.extent(0)),
      KOKKOS_LAMBDA(const int i) { y(i) = alpha * x(i) + beta * y(i); });
#endif
}

}  // namespace shoal::cfd::blas
