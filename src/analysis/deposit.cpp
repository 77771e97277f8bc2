#include "analysis/deposit.hpp"

#include <algorithm>
#include <cmath>

#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::analysis {

template <class ExecSpace>
DepositProfile deposit_profile(dem::DemSystem<ExecSpace>& dem, int flow_axis, int up_axis, double bin,
                               double packing, double threshold, int median_bins) {
  using memory_space = typename ExecSpace::memory_space;
  const ExecSpace space = dem.execution_space();
  const dem::Box& box = dem.box();
  DepositProfile out;
  out.bin = bin;
  out.front = box.lo[flow_axis];
  const auto& p = dem.geometry();  // positions and radii only: no deferred kick applied
  const int n = static_cast<int>(p.n);
  const double lo = box.lo[flow_axis];
  const int nbins = std::max(1, static_cast<int>(std::ceil(box.length[flow_axis] / bin)));
  Kokkos::View<double*, memory_space> volume("shoal::analysis::deposit_volume", nbins);
  Kokkos::parallel_for(
      "shoal::analysis::deposit_histogram", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        const double r = p.radius(i);
        const int k = shoal::clamp(static_cast<int>(shoal::floor((p.x(i, flow_axis) - lo) / bin)), 0, nbins - 1);
        Kokkos::atomic_add(&volume(k), 4.0 / 3.0 * pi * r * r * r);
      });
  double top = -1e300;
  Kokkos::parallel_reduce(
      "shoal::analysis::deposit_height", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        const double h = p.x(i, up_axis) + p.radius(i);
        if (h > m) m = h;
      },
      Kokkos::Max<double>(top));
  const auto& comm = parallel::world();
  top = comm.max(top);
  const double grains = comm.sum(static_cast<double>(n));
  out.height = grains > 0 ? top - box.lo[up_axis] : 0.0;
  const int across = 3 - flow_axis - up_axis;
  const double bin_area = bin * box.length[across];
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), volume);
  comm.sum(hv.data(), nbins);
  out.thickness.resize(static_cast<std::size_t>(nbins));
  int thickest = 0;
  for (int k = 0; k < nbins; ++k) {
    out.thickness[static_cast<std::size_t>(k)] = hv(k) / (bin_area * packing);
    if (out.thickness[static_cast<std::size_t>(k)] > out.thickness[static_cast<std::size_t>(thickest)]) thickest = k;
  }
  // The deposit is contiguous: walk downstream from its thickest bin while it stays
  // at least `threshold` thick; grains that rolled away (even into a pile against a
  // far wall) lie beyond a gap and do not count. The walk reads the median over
  // `median_bins` bins centred on each (the window cut at the domain's ends).
  const int half = std::max(0, median_bins / 2);
  std::vector<double> window;
  auto filtered = [&](int c) {
    if (half == 0) return out.thickness[static_cast<std::size_t>(c)];
    window.clear();
    for (int q = std::max(0, c - half); q <= std::min(nbins - 1, c + half); ++q)
      window.push_back(out.thickness[static_cast<std::size_t>(q)]);
    const auto mid = window.begin() + static_cast<std::ptrdiff_t>(window.size() / 2);
    std::nth_element(window.begin(), mid, window.end());
    if (window.size() % 2 == 1) return *mid;
    const double upper = *mid;  // an even window (cut at an end): the mean of the middle two
    return 0.5 * (upper + *std::max_element(window.begin(), mid));
  };
  int k = thickest;
  while (k < nbins && filtered(k) >= threshold) ++k;
  out.front = lo + k * bin;
  return out;
}

#define SHOAL_INSTANTIATE_DEPOSIT(SPACE) \
  template DepositProfile deposit_profile(dem::DemSystem<SPACE>&, int, int, double, double, double, int);
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEPOSIT)

}  // namespace shoal::analysis
