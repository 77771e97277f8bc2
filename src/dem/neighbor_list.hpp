// Verlet neighbour list built from a cell grid, stored as CSR, carrying the
// tangential-spring history of every listed pair across rebuilds and reorders.
//
// Half lists hold a pair once, in the row of the grain with the smaller global
// id; because ids travel with grains, a pair keeps its row through every
// reorder and its history is found again by a search of that row. Full lists
// hold each pair in both rows; the two springs stay exact negatives of each
// other because the kernel evaluates them with mirrored operands.
#pragma once

#include <stdexcept>
#include <string>

#include <Kokkos_Core.hpp>

#include "dem/box.hpp"
#include "dem/particle_set.hpp"

namespace shoal::dem {

/// Neighbour entries store j, or ~j (< 0) while the pair is in contact and its
/// spring in `history` is live; a pair that is apart never touches its spring.
KOKKOS_INLINE_FUNCTION int neighbor_index(int code) { return code < 0 ? ~code : code; }
KOKKOS_INLINE_FUNCTION bool neighbor_touching(int code) { return code < 0; }

/// Visits every neighbour candidate j of grain i once (within r_i + r_j + skin),
/// deduplicating short periodic axes. A functor, not a lambda: CUDA device
/// lambdas cannot be generic.
template <class MemorySpace>
struct CandidateSearch {
  Kokkos::View<double* [3], MemorySpace> x;
  Kokkos::View<double*, MemorySpace> r;
  Kokkos::View<std::int64_t*, MemorySpace> id;
  Kokkos::View<int*, MemorySpace> cell_of, start, cell_particles;
  int cells[3];
  int stride[3];  // linear cell index = sum over axes of cell coordinate x stride
  Box box;
  bool half_list;
  double skin;
  int owned = 2147483647;  // rows from here on are ghosts: no pair of two ghosts is listed

  template <class Visit>
  KOKKOS_INLINE_FUNCTION void operator()(int i, Visit&& visit) const {
    const int c0 = cells[0], c1 = cells[1], c2 = cells[2];
    const int c = cell_of(i);
    const int ix = (c / stride[0]) % c0, iy = (c / stride[1]) % c1, iz = (c / stride[2]) % c2;
    const int cc[3] = {ix, iy, iz};
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      if (box.periodic[a]) {
        lo[a] = cells[a] <= 2 ? 0 : -1;
        hi[a] = cells[a] == 1 ? 0 : 1;
      } else {
        lo[a] = cc[a] > 0 ? -1 : 0;
        hi[a] = cc[a] < cells[a] - 1 ? 1 : 0;
      }
    }
    const Vec3 xi{x(i, 0), x(i, 1), x(i, 2)};
    for (int dz = lo[2]; dz <= hi[2]; ++dz)
      for (int dy = lo[1]; dy <= hi[1]; ++dy)
        for (int dx = lo[0]; dx <= hi[0]; ++dx) {
          const int jx = (ix + dx + c0) % c0, jy = (iy + dy + c1) % c1, jz = (iz + dz + c2) % c2;
          const int cj = jx * stride[0] + jy * stride[1] + jz * stride[2];
          for (int s = start(cj); s < start(cj + 1); ++s) {
            const int j = cell_particles(s);
            if (j == i || (half_list && !(id(i) < id(j))) || (i >= owned && j >= owned)) continue;
            const Vec3 d = box.separation(xi, Vec3{x(j, 0), x(j, 1), x(j, 2)});
            const double reach = r(i) + r(j) + skin;
            if (norm2(d) < reach * reach) visit(j);
          }
        }
  }
};

/// Sorts values[start(s), start(s + 1)) ascending for each of the `segments` segments (short
/// ones: an insertion sort per segment): what atomics filled in a racy order, put in one order.
template <class ExecSpace, class Starts, class Values>
void sort_each_segment(const ExecSpace& space, const Starts& start, const Values& values, int segments) {
  Kokkos::parallel_for(
      "shoal::dem::sort_each_segment", Kokkos::RangePolicy<ExecSpace>(space, 0, segments), KOKKOS_LAMBDA(int c) {
        for (int a = start(c) + 1; a < start(c + 1); ++a) {
          const int key = values(a);
          int b = a - 1;
          while (b >= start(c) && values(b) > key) {
            values(b + 1) = values(b);
            --b;
          }
          values(b + 1) = key;
        }
      });
}

template <class ExecSpace>
class NeighborList {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using int_view = Kokkos::View<int*, memory_space>;
  using history_view = Kokkos::View<float* [3], memory_space>;  // springs, single precision

  bool half = true;
  double skin = 0;
  int_view offsets;    // n + 1
  int_view neighbors;  // offsets(n) entries
  history_view history;
  /// Rolling springs (contact.rolling_model = "spring"), entry by entry as `history`;
  /// empty unless `rolling`.
  bool rolling = false;
  history_view rolling_history;
  int entries = 0;
  /// A distributed run's rows: the first `owned_rows` are the process's own grains, the rest
  /// ghosts (-1: every row is owned). A pair of two ghosts is never listed, and the ghost rows
  /// are listed (with their owned partners) only where `ghost_rows` asks: a half list whose
  /// boundary pairs both processes evaluate holds a pair with a smaller-id ghost in the ghost's row.
  int owned_rows = -1;
  bool ghost_rows = true;
  /// Slabs of the host half-list force pass: the cells along the slowest-numbered axis
  /// cut into `slabs` slabs of at least two cells (an even count on a periodic axis), so
  /// a slab's rows write only grains of its own slab and the edges of its two neighbours:
  /// slabs of one parity never write the same grain. slab_start (slabs + 1) gives each
  /// slab's rows; slabs = 0 when the rows are not ordered by slab (not reordered at this
  /// build) or the axis is too short.
  int slabs = 0;
  int_view slab_start;

  // Cell grid (rebuilt with the list).
  int cells[3] = {1, 1, 1};
  double cell_width[3] = {1, 1, 1};
  // Cells are numbered with the axis of most cells varying slowest (the slab axis).
  int stride[3] = {1, 1, 1};
  int slow_axis = 2;
  int_view cell_of, cell_start, cell_fill, cell_particles;

  /// Sorts grains into cells of width >= cutoff (particles must lie in or near the box).
  void bin(const ExecSpace& space, const ParticleSet<memory_space>& p, const Box& box,
           double cutoff) {
    const int n = static_cast<int>(p.n);
    for (int a = 0; a < 3; ++a) {
      cells[a] = static_cast<int>(box.length[a] / cutoff);
      if (cells[a] < 1) cells[a] = 1;
      if (cells[a] > 1024) cells[a] = 1024;  // bounds memory for sparse, huge boxes
      cell_width[a] = box.length[a] / cells[a];
      if (box.periodic[a] && box.length[a] < 2 * cutoff)
        throw std::runtime_error(std::string("shoal::dem: periodic axis ") + "xyz"[a] +
                                 " is shorter than twice the neighbour cutoff; enlarge the domain");
    }
    const int ncell = cells[0] * cells[1] * cells[2];
    int slow = 0;  // most cells; ties to a walled axis (no even-count rule for its slabs)
    for (int a = 1; a < 3; ++a)
      if (cells[a] > cells[slow] || (cells[a] == cells[slow] && box.periodic[slow] && !box.periodic[a])) slow = a;
    const int fast = slow == 0 ? 1 : 0;
    const int mid = 3 - slow - fast;
    slow_axis = slow;
    stride[fast] = 1;
    stride[mid] = cells[fast];
    stride[slow] = cells[fast] * cells[mid];
    if (static_cast<int>(cell_start.extent(0)) != ncell + 1) {
      cell_start = int_view("shoal::dem::cell_start", ncell + 1);
      cell_fill = int_view("shoal::dem::cell_fill", ncell);
    }
    if (static_cast<int>(cell_of.extent(0)) != n) {
      cell_of = int_view("shoal::dem::cell_of", n);
      cell_particles = int_view("shoal::dem::cell_particles", n);
    }
    Kokkos::deep_copy(space, cell_fill, 0);
    auto x = p.x;
    auto cell_of_ = cell_of;
    auto fill = cell_fill;
    const int c0 = cells[0], c1 = cells[1], c2 = cells[2];
    const int s0 = stride[0], s1 = stride[1], s2 = stride[2];
    const double w0 = cell_width[0], w1 = cell_width[1], w2 = cell_width[2];
    const Box b = box;
    Kokkos::parallel_for(
        "shoal::dem::bin_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
          const int ix = shoal::clamp(static_cast<int>(shoal::floor((x(i, 0) - b.lo[0]) / w0)), 0, c0 - 1);
          const int iy = shoal::clamp(static_cast<int>(shoal::floor((x(i, 1) - b.lo[1]) / w1)), 0, c1 - 1);
          const int iz = shoal::clamp(static_cast<int>(shoal::floor((x(i, 2) - b.lo[2]) / w2)), 0, c2 - 1);
          const int c = ix * s0 + iy * s1 + iz * s2;
          cell_of_(i) = c;
          Kokkos::atomic_fetch_add(&fill(c), 1);
        });
    auto start = cell_start;
    Kokkos::parallel_scan(
        "shoal::dem::bin_scan", Kokkos::RangePolicy<ExecSpace>(space, 0, ncell + 1),
        KOKKOS_LAMBDA(int c, int& sum, bool final) {
          const int count = c < ncell ? fill(c) : 0;
          if (final) start(c) = sum;
          sum += count;
        });
    Kokkos::deep_copy(space, cell_fill, 0);
    auto cp = cell_particles;
    Kokkos::parallel_for(
        "shoal::dem::bin_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
          const int c = cell_of_(i);
          cp(start(c) + Kokkos::atomic_fetch_add(&fill(c), 1)) = i;
        });
    // Atomics fill cells in a racy order; sorting each (short) cell makes the
    // list, and so every force sum, independent of thread timing.
    sort_each_segment(space, start, cp, ncell);
  }

  /// Builds the list for cutoff r_i + r_j + skin. `old_of_new` maps each grain's
  /// current index to its index in the previous list (empty: unchanged order);
  /// histories of pairs present in both lists are carried over.
  void build(const ExecSpace& space, const ParticleSet<memory_space>& p, const Box& box,
             double max_radius, const int_view& old_of_new) {
    const int n = static_cast<int>(p.n);
    const double cutoff = 2 * max_radius + skin;
    bin(space, p, box, cutoff);

    int_view counts("shoal::dem::neighbor_counts", n + 1);
    auto x = p.x;
    auto r = p.radius;
    auto id = p.id;
    auto cell_of_ = cell_of;
    auto start = cell_start;
    auto cp = cell_particles;
    const int c0 = cells[0], c1 = cells[1], c2 = cells[2];
    const Box b = box;
    const bool half_list = half;
    const double skin_ = skin;

    CandidateSearch<memory_space> for_each_candidate{
        x, r, id, cell_of_, start, cp, {c0, c1, c2}, {stride[0], stride[1], stride[2]}, b, half_list, skin_};
    if (owned_rows >= 0) for_each_candidate.owned = owned_rows;
    const int listed = owned_rows >= 0 && !ghost_rows ? owned_rows : n;  // rows with entries

    Kokkos::parallel_for(
        "shoal::dem::neighbor_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
          int count = 0;
          if (i < listed) for_each_candidate(i, [&](int) { ++count; });
          counts(i) = count;
        });
    int_view new_offsets("shoal::dem::neighbor_offsets", n + 1);
    int total = 0;
    Kokkos::parallel_scan(
        "shoal::dem::neighbor_scan", Kokkos::RangePolicy<ExecSpace>(space, 0, n + 1),
        KOKKOS_LAMBDA(int i, int& sum, bool final) {
          const int count = i < n ? counts(i) : 0;
          if (final) new_offsets(i) = sum;
          sum += count;
        },
        total);
    int_view new_neighbors("shoal::dem::neighbors", total);
    Kokkos::parallel_for(
        "shoal::dem::neighbor_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, listed), KOKKOS_LAMBDA(int i) {
          int k = new_offsets(i);
          for_each_candidate(i, [&](int j) { new_neighbors(k++) = j; });
        });

    find_slabs(space, n, box);

    // Carry the springs of pairs that were already listed.
    history_view new_history("shoal::dem::contact_history", total);
    history_view new_rolling("shoal::dem::rolling_history", rolling ? total : 0);
    if (entries > 0 && static_cast<int>(offsets.extent(0)) > 0) {
      auto old_offsets = offsets;
      auto old_neighbors = neighbors;
      auto old_history = history;
      auto old_rolling = rolling_history;
      const bool carry_rolling = rolling && static_cast<int>(old_rolling.extent(0)) == entries;
      auto map = old_of_new;
      const bool remap = old_of_new.extent(0) == static_cast<std::size_t>(n);
      const int old_n = static_cast<int>(old_offsets.extent(0)) - 1;
      Kokkos::parallel_for(
          "shoal::dem::history_transfer", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
          KOKKOS_LAMBDA(int i) {
            const int oi = remap ? map(i) : i;
            if (oi >= old_n) return;
            for (int k = new_offsets(i); k < new_offsets(i + 1); ++k) {
              const int j = new_neighbors(k);
              const int oj = remap ? map(j) : j;
              for (int q = old_offsets(oi); q < old_offsets(oi + 1); ++q)
                if (neighbor_index(old_neighbors(q)) == oj) {
                  if (neighbor_touching(old_neighbors(q))) {
                    for (int c = 0; c < 3; ++c) new_history(k, c) = old_history(q, c);
                    if (carry_rolling)
                      for (int c = 0; c < 3; ++c) new_rolling(k, c) = old_rolling(q, c);
                    new_neighbors(k) = ~j;
                  }
                  break;
                }
            }
          });
    }
    offsets = new_offsets;
    neighbors = new_neighbors;
    history = new_history;
    rolling_history = new_rolling;
    entries = total;
    // The bins are needed only while building: released, they cost no memory between builds.
    cell_of = int_view();
    cell_particles = int_view();
    cell_start = int_view();
    cell_fill = int_view();
  }

  /// Sets slabs and slab_start from the bins of this build (see `slabs`).
  void find_slabs(const ExecSpace& space, int n, const Box& box) {
    const int along = cells[slow_axis];
    int count = along / 2;
    if (box.periodic[slow_axis]) count -= count % 2;
    slabs = 0;
    if (count < 2 || n == 0) return;
    const int per = stride[slow_axis];
    auto cell_of_ = cell_of;
    int disorder = 0;
    Kokkos::parallel_reduce(
        "shoal::dem::slab_order", Kokkos::RangePolicy<ExecSpace>(space, 1, n),
        KOKKOS_LAMBDA(int i, int& bad) {
          const int a = (cell_of_(i - 1) / per) * count / along, b = (cell_of_(i) / per) * count / along;
          if (b < a) ++bad;
        },
        disorder);
    if (disorder > 0) return;
    if (static_cast<int>(slab_start.extent(0)) != count + 1) slab_start = int_view("shoal::dem::slab_start", count + 1);
    auto start = cell_start;
    auto ss = slab_start;
    Kokkos::parallel_for(
        "shoal::dem::slab_start", Kokkos::RangePolicy<ExecSpace>(space, 0, count + 1), KOKKOS_LAMBDA(int s) {
          // first cell coordinate q with q * count / along >= s
          const int q = (s * along + count - 1) / count;
          ss(s) = start(q * per);
        });
    slabs = count;
  }

  std::size_t bytes() const {
    return offsets.extent(0) * sizeof(int) + neighbors.extent(0) * (sizeof(int) + 3 * sizeof(float)) +
           rolling_history.extent(0) * 3 * sizeof(float) +
           cell_of.extent(0) * 2 * sizeof(int) + cell_start.extent(0) * 2 * sizeof(int) +
           slab_start.extent(0) * sizeof(int);
  }
};

}  // namespace shoal::dem
