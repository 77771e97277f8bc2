#include "parallel/decomposition.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "core/scene_error.hpp"

namespace shoal::parallel {

namespace {
[[noreturn]] void layout_error(const core::Scene& scene, const std::string& what) {
  throw core::SceneError("shoal::scene: " + scene.file + ": key 'parallel.ranks': " + what);
}
}  // namespace

RankGrid choose_grid(const core::Scene& scene, int processes) {
  RankGrid g;
  const auto& want = scene.parallel.ranks;
  const bool automatic = want[0] == 0 && want[1] == 0 && want[2] == 0;
  std::array<double, 3> length{};
  for (std::size_t a = 0; a < 3; ++a) length[a] = scene.hi[a] - scene.lo[a];
  if (automatic) {
    const auto longest = std::size_t(std::max_element(length.begin(), length.end()) - length.begin());
    g.dims = {1, 1, 1};
    g.dims[longest] = processes;
  } else {
    g.dims = want;
    if (g.size() != processes)
      layout_error(scene, "[" + std::to_string(want[0]) + ", " + std::to_string(want[1]) + ", " +
                              std::to_string(want[2]) + "] is " + std::to_string(g.size()) +
                              " processes, but the run has " + std::to_string(processes) +
                              " (mpirun -np); make their product the process count, or write \"auto\"");
  }
  if (scene.has_particles) {
    const double cutoff = scene.particles.max_diameter() + 2 * scene.neighbors.skin;
    for (std::size_t a = 0; a < 3; ++a)
      if (g.dims[a] > 1 && length[a] / g.dims[a] < cutoff)
        layout_error(scene, std::to_string(g.dims[a]) + " processes along " + std::string(1, char('x' + a)) +
                                " leave boxes " + std::to_string(length[a] / g.dims[a]) +
                                " m wide, less than one ghost layer (" + std::to_string(cutoff) +
                                " m: the largest diameter plus two skins); use fewer processes along that axis");
  }
  return g;
}

std::vector<int> adjacent_processes(const RankGrid& grid, int rank, const std::array<bool, 3>& periodic) {
  const auto c = grid.coords(rank);
  std::vector<int> out;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int d[3] = {dx, dy, dz};
        std::array<int, 3> q{};
        bool inside = true;
        for (std::size_t a = 0; a < 3; ++a) {
          const int n = grid.dims[a];
          int k = c[a] + d[a];
          if (n == 1 && d[a] != 0) inside = false;  // one box along a: its own images only
          if (k < 0 || k >= n) {
            if (periodic[a]) k = (k + n) % n;
            else inside = false;
          }
          q[a] = k;
        }
        if (inside) out.push_back(grid.rank_of(q));
      }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<double> balanced_cuts(const std::vector<double>& histogram, double lo, double hi, int parts,
                                  double min_width) {
  std::vector<double> cuts(std::size_t(parts) + 1, lo);
  cuts.back() = hi;
  const std::size_t bins = histogram.size();
  double total = 0;
  for (double h : histogram) total += h;
  const double width = bins ? (hi - lo) / double(bins) : 0.0;
  if (total <= 0 || bins == 0) {  // nothing to balance: equal slabs
    for (int k = 1; k < parts; ++k) cuts[std::size_t(k)] = lo + (hi - lo) * k / parts;
    return cuts;
  }
  // Walk the cumulative count; cut k sits where it reaches k/parts of the total.
  double below = 0;
  std::size_t b = 0;
  for (int k = 1; k < parts; ++k) {
    const double target = total * k / parts;
    while (b < bins && below + histogram[b] < target) below += histogram[b++];
    const double inside = b < bins && histogram[b] > 0 ? (target - below) / histogram[b] : 0.0;
    cuts[std::size_t(k)] = lo + width * (double(b) + inside);
  }
  // Thinnest slab: push cuts apart from the left, then from the right, where the span allows.
  const double w = std::min(min_width, (hi - lo) / parts);
  for (int k = 1; k < parts; ++k) cuts[std::size_t(k)] = std::max(cuts[std::size_t(k)], cuts[std::size_t(k) - 1] + w);
  for (int k = parts - 1; k >= 1; --k)
    cuts[std::size_t(k)] = std::min(cuts[std::size_t(k)], cuts[std::size_t(k) + 1] - w);
  return cuts;
}

double imbalance(const std::vector<std::int64_t>& counts) {
  if (counts.empty()) return 1.0;
  double sum = 0, most = 0;
  for (auto c : counts) {
    sum += double(c);
    most = std::max(most, double(c));
  }
  return sum > 0 ? most * double(counts.size()) / sum : 1.0;
}

}  // namespace shoal::parallel
