// How a distributed run splits its domain: a Cartesian grid of process boxes whose cut planes
// move to even out the grain counts (shifting cuts, as LAMMPS's `balance` does).
//
// The pieces here are the geometry and the balance rule, independent of what is decomposed:
// choose_grid checks a scene's [parallel] layout against the process count, balanced_cuts
// places one axis's cut planes from a histogram of the grains summed over every process, and
// imbalance is the number a run reports (max/mean grains per process).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "core/scene.hpp"

namespace shoal::parallel {

/// Processes along x, y, z; process p sits at coords(p), x fastest.
struct RankGrid {
  std::array<int, 3> dims{1, 1, 1};
  int size() const { return dims[0] * dims[1] * dims[2]; }
  std::array<int, 3> coords(int rank) const {
    return {rank % dims[0], (rank / dims[0]) % dims[1], rank / (dims[0] * dims[1])};
  }
  int rank_of(const std::array<int, 3>& c) const { return c[0] + dims[0] * (c[1] + dims[1] * c[2]); }
};

/// The processes whose boxes touch process `rank`'s (the 3 x 3 x 3 block of boxes around it,
/// wrapping along the periodic axes), `rank` included, ascending. With every box at least one
/// ghost layer wide, every ghost a box needs, and every grain that moved less than a skin since
/// the last list build, comes from these.
std::vector<int> adjacent_processes(const RankGrid& grid, int rank, const std::array<bool, 3>& periodic);

/// The grid for `processes` processes: [parallel] ranks as given (their product must equal
/// `processes`), or "auto": slabs along the longest axis of the domain. Throws core::SceneError
/// naming parallel.ranks when the layout does not match the process count, or when a process
/// box would be thinner than one ghost layer (the largest grain diameter plus two skins: a
/// pair's cutoff and a skin of travel) along an axis.
RankGrid choose_grid(const core::Scene& scene, int processes);

/// parts + 1 cut positions from lo to hi along one axis (cuts[0] = lo, cuts[parts] = hi) such
/// that each of the parts slabs holds as nearly as possible the same share of `histogram`
/// (counts in equal bins spanning [lo, hi)); a cut falls inside a bin by linear interpolation.
/// Each slab is at least min_width wide where (hi - lo) allows.
std::vector<double> balanced_cuts(const std::vector<double>& histogram, double lo, double hi, int parts,
                                  double min_width);

/// max / mean of the counts (1 for a perfect balance; 1 for an empty run).
double imbalance(const std::vector<std::int64_t>& counts);

}  // namespace shoal::parallel
