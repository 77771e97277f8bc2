// DemSystem over several processes: the decomposition of the grains into process boxes, the
// migration of grains (with their springs) at list builds, and the ghost copies around each box.
//
// Each process owns the grains whose centres lie in its box (rows [0, size())) and holds, after
// them, ghost copies of every grain within the ghost layer (cutoff + skin) of its faces, shifted
// to their periodic image where an axis wraps across processes. The list never holds a pair of
// two ghosts. A pair of an owned grain and a ghost is evaluated in one of two ways
// (parallel.boundary_pairs):
//   "both": each of the two processes evaluates it for its own grain, from the same positions
//     and velocities, so an owned grain's force is complete without sending forces back. A half
//     list holds the pair in the row of its smaller id, a ghost's row included; the spring
//     evolves on both processes from the same operands (ghosts bring their springs).
//   "once": only the owner of the smaller-id grain evaluates it (ghost rows hold no pairs); the
//     reaction lands in the ghost's row and the reverse communication adds it to the ghost's
//     owner's row, summed in a fixed order (each owned row's ghost copies in entry order).
// A full list holds every pair in both grains' rows: only owned rows are listed, both ways.
// Only owned rows are integrated; the ghosts take their owners' positions and velocities after
// every drift. At a
// list build every grain goes to the owner of its box with every per-grain array and the live
// springs of its list row keyed by the partner's global id; the new list finds them again by id.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "dem/dem_system.hpp"
#include "dem/list_marks.hpp"
#include "dem/migration.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"
#include "parallel/view_exchange.hpp"

namespace shoal::dem {

namespace {

/// The rows order(k), k < n, with key(order(k)) == value, in the order of k.
template <class ExecSpace, class Order, class Keys>
Kokkos::View<int*, typename ExecSpace::memory_space> rows_where(const ExecSpace& space, const Order& order,
                                                                 const Keys& key, int n, int value) {
  using memory_space = typename ExecSpace::memory_space;
  int count = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::rows_where_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int k, int& c) { c += key(order(k)) == value ? 1 : 0; }, count);
  Kokkos::View<int*, memory_space> rows("shoal::dem::rows_where", count);
  Kokkos::parallel_scan(
      "shoal::dem::rows_where_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int k, int& at, bool final) {
        const int i = order(k);
        if (key(i) != value) return;
        if (final) rows(at) = i;
        ++at;
      });
  return rows;
}

/// Small host array on the device (cut planes, grid dims).
template <class MemorySpace>
Kokkos::View<double*, MemorySpace> to_device(const std::vector<double>& v) {
  Kokkos::View<double*, MemorySpace> d("shoal::dem::small", v.size());
  auto h = Kokkos::create_mirror_view(d);
  for (std::size_t k = 0; k < v.size(); ++k) h(k) = v[k];
  Kokkos::deep_copy(d, h);
  return d;
}

/// The cut planes of every axis in one array: axis a's dims[a] + 1 planes from start[a].
struct CutTable {
  int dims[3] = {1, 1, 1};
  int start[3] = {0, 0, 0};
};

/// Owner of each of the first n grains: the process whose box holds its centre.
template <class ExecSpace, class Positions, class Cuts>
Kokkos::View<int*, typename ExecSpace::memory_space> owners(const ExecSpace& space, const Positions& x, int n,
                                                            const Cuts& cuts, const CutTable t) {
  Kokkos::View<int*, typename ExecSpace::memory_space> owner("shoal::dem::owner", n);
  Kokkos::parallel_for(
      "shoal::dem::owners", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        int c[3];
        for (int a = 0; a < 3; ++a) {
          int k = 0;
          while (k < t.dims[a] - 1 && x(i, a) >= cuts(t.start[a] + k + 1)) ++k;
          c[a] = k;
        }
        owner(i) = c[0] + t.dims[0] * (c[1] + t.dims[1] * c[2]);
      });
  return owner;
}

/// Ghost entries for process d: (row, image shift) of every owned grain whose image lies within
/// the ghost layer of d's box, the unshifted image excluded when d is this process.
struct GhostTest {
  CutTable t;
  int target[3] = {0, 0, 0};  // d's grid coordinates
  double width = 0;
  double length[3] = {0, 0, 0};
  int wraps[3] = {0, 0, 0};  // periodic and split: images at -L, 0, +L
  bool self = false;

  template <class Cuts>
  KOKKOS_INLINE_FUNCTION bool inside(const Cuts& cuts, const double y[3]) const {
    for (int a = 0; a < 3; ++a) {
      if (t.dims[a] == 1) continue;
      const double lo = cuts(t.start[a] + target[a]) - width, hi = cuts(t.start[a] + target[a] + 1) + width;
      if (y[a] < lo || y[a] >= hi) return false;
    }
    return true;
  }
  /// Visits every image of x (shift s) that d needs.
  template <class Cuts, class Visit>
  KOKKOS_INLINE_FUNCTION void images(const Cuts& cuts, const double x[3], Visit&& visit) const {
    const int r0 = wraps[0] ? 1 : 0, r1 = wraps[1] ? 1 : 0, r2 = wraps[2] ? 1 : 0;
    for (int s2 = -r2; s2 <= r2; ++s2)
      for (int s1 = -r1; s1 <= r1; ++s1)
        for (int s0 = -r0; s0 <= r0; ++s0) {
          if (self && s0 == 0 && s1 == 0 && s2 == 0) continue;
          const double shift[3] = {s0 * length[0], s1 * length[1], s2 * length[2]};
          const double y[3] = {x[0] + shift[0], x[1] + shift[1], x[2] + shift[2]};
          if (inside(cuts, y)) visit(shift);
        }
  }
};

template <class ExecSpace, class Positions, class Cuts>
int ghost_entries(const ExecSpace& space, const Positions& x, int n, const Cuts& cuts, const GhostTest test,
                  Kokkos::View<int*, typename ExecSpace::memory_space>& rows,
                  Kokkos::View<double* [3], typename ExecSpace::memory_space>& shifts) {
  using memory_space = typename ExecSpace::memory_space;
  Kokkos::View<int*, memory_space> count("shoal::dem::ghost_count", n + 1);
  Kokkos::parallel_for(
      "shoal::dem::ghost_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        const double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
        int c = 0;
        test.images(cuts, xi, [&](const double*) { ++c; });
        count(i + 1) = c;
      });
  const int total = scan_counts(space, count);
  rows = Kokkos::View<int*, memory_space>("shoal::dem::ghost_rows", total);
  shifts = Kokkos::View<double* [3], memory_space>("shoal::dem::ghost_shifts", total);
  auto r = rows;
  auto s = shifts;
  Kokkos::parallel_for(
      "shoal::dem::ghost_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        const double xi[3] = {x(i, 0), x(i, 1), x(i, 2)};
        int at = count(i);
        test.images(cuts, xi, [&](const double* sh) {
          r(at) = i;
          for (int a = 0; a < 3; ++a) s(at, a) = sh[a];
          ++at;
        });
      });
  return total;
}

/// Carried springs of the listed rows out of a carried table (offsets, values) of all rows.
template <class ExecSpace, class Rows>
void select_carried(const ExecSpace& space, const Rows& rows, const Kokkos::View<int*, typename ExecSpace::memory_space>& off,
                    const Kokkos::View<double*, typename ExecSpace::memory_space>& val,
                    Kokkos::View<int*, typename ExecSpace::memory_space>& out_off,
                    Kokkos::View<double*, typename ExecSpace::memory_space>& out_val) {
  using memory_space = typename ExecSpace::memory_space;
  const int n = static_cast<int>(rows.extent(0));
  out_off = Kokkos::View<int*, memory_space>("shoal::dem::carried_offsets", n + 1);
  auto o = out_off;
  Kokkos::parallel_for(
      "shoal::dem::select_carried_count", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int k) { o(k + 1) = off(rows(k) + 1) - off(rows(k)); });
  const int total = scan_counts(space, o);
  out_val = Kokkos::View<double*, memory_space>("shoal::dem::carried_values", std::size_t(total) * kCarriedWidth);
  auto v = out_val;
  Kokkos::parallel_for(
      "shoal::dem::select_carried_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        const std::size_t from = std::size_t(off(rows(k))) * kCarriedWidth, to = std::size_t(o(k)) * kCarriedWidth;
        const std::size_t m = std::size_t(o(k + 1) - o(k)) * kCarriedWidth;
        for (std::size_t q = 0; q < m; ++q) v(to + q) = val(from + q);
      });
}

/// Adds each entry's shift to the positions packed at the start of its record.
template <class ExecSpace, class Buffer, class Shifts>
void shift_packed_positions(const ExecSpace& space, const Buffer& buf, const Shifts& shift, int stride) {
  Kokkos::parallel_for(
      "shoal::dem::shift_packed", Kokkos::RangePolicy<ExecSpace>(space, 0, int(shift.extent(0))), KOKKOS_LAMBDA(int k) {
        for (int a = 0; a < 3; ++a) buf(std::size_t(k) * std::size_t(stride) + std::size_t(a)) += shift(k, a);
      });
}

/// Histogram of the first n positions along axis a over bins spanning [lo, hi).
template <class ExecSpace, class Positions>
std::vector<double> axis_histogram(const ExecSpace& space, const Positions& x, int n, int a, double lo, double hi,
                                   int bins) {
  Kokkos::View<double*, typename ExecSpace::memory_space> h("shoal::dem::histogram", bins);
  const double scale = bins / (hi - lo);
  Kokkos::parallel_for(
      "shoal::dem::histogram", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        int b = static_cast<int>(shoal::floor((x(i, a) - lo) * scale));
        b = b < 0 ? 0 : (b >= bins ? bins - 1 : b);
        Kokkos::atomic_add(&h(b), 1.0);
      });
  auto hh = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), h);
  return std::vector<double>(hh.data(), hh.data() + bins);
}

/// Row offsets (the exclusive scan) of per-row spring counts held in pieces of device buffers
/// (one piece per message, counts stored as doubles), concatenated in order.
template <class ExecSpace, class Piece>
Kokkos::View<int*, typename ExecSpace::memory_space> offsets_of(const ExecSpace& space, const std::vector<Piece>& pieces) {
  std::size_t rows = 0;
  for (const auto& p : pieces) rows += p.extent(0);
  Kokkos::View<int*, typename ExecSpace::memory_space> off("shoal::dem::carried_offsets", rows + 1);
  int at = 0;
  for (const auto& p : pieces) {
    const int first = at;
    Kokkos::parallel_for(
        "shoal::dem::carried_counts", Kokkos::RangePolicy<ExecSpace>(space, 0, int(p.extent(0))),
        KOKKOS_LAMBDA(int k) { off(first + k + 1) = static_cast<int>(p(k)); });
    at += int(p.extent(0));
  }
  scan_counts(space, off);
  return off;
}

/// The pieces concatenated in order.
template <class ExecSpace, class Piece>
Kokkos::View<double*, typename ExecSpace::memory_space> concatenate(const ExecSpace& space, const std::vector<Piece>& pieces) {
  std::size_t total = 0;
  for (const auto& p : pieces) total += p.extent(0);
  Kokkos::View<double*, typename ExecSpace::memory_space> all("shoal::dem::carried_values", total);
  std::size_t at = 0;
  for (const auto& p : pieces) {
    if (p.extent(0) == 0) continue;
    Kokkos::deep_copy(space, Kokkos::subview(all, std::make_pair(at, at + p.extent(0))), p);
    at += p.extent(0);
  }
  return all;
}

/// buf(at + k) = the spring count of listed row k (offsets o: o(k + 1) - o(k)).
template <class ExecSpace, class Buffer>
void pack_spring_counts(const ExecSpace& space, const Kokkos::View<int*, typename ExecSpace::memory_space>& o,
                        const Buffer& buf) {
  Kokkos::parallel_for(
      "shoal::dem::pack_spring_counts", Kokkos::RangePolicy<ExecSpace>(space, 0, int(o.extent(0)) - 1),
      KOKKOS_LAMBDA(int k) { buf(k) = static_cast<double>(o(k + 1) - o(k)); });
}

/// Adds one exchange's messages to other processes (send[r] doubles to process r; this
/// process's own segment is not sent) to the run's tallies.
void tally_sent(const std::vector<int>& send, int me, double& bytes, std::int64_t& messages) {
  for (std::size_t r = 0; r < send.size(); ++r) {
    if (int(r) == me || send[r] == 0) continue;
    bytes += static_cast<double>(send[r]) * sizeof(double);
    ++messages;
  }
}

/// A buffer kept between steps: re-made (zeroed) only when its size changes.
template <class Buffer>
void keep_size(Buffer& b, std::size_t size, const char* label) {
  if (b.extent(0) != size) b = Buffer(std::string(label), size);
}

/// Values per process from entries per process (counts[r] x width).
std::vector<int> scaled(const std::vector<int>& counts, int width) {
  std::vector<int> v(counts.size());
  for (std::size_t r = 0; r < counts.size(); ++r) v[r] = counts[r] * width;
  return v;
}

/// Whether any of the first n grains has an owner outside `near` (near(p) != 0 for the near
/// processes).
template <class ExecSpace, class Owners>
bool any_far(const ExecSpace& space, const Owners& owner, int n, const Kokkos::View<int*, typename ExecSpace::memory_space>& near) {
  int far = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::any_far", Kokkos::RangePolicy<ExecSpace>(space, 0, n),
      KOKKOS_LAMBDA(int i, int& c) { c += near(owner(i)) ? 0 : 1; }, far);
  return far > 0;
}

template <class ExecSpace>
Kokkos::View<int*, typename ExecSpace::memory_space> iota(const ExecSpace& space, int n, int first = 0) {
  Kokkos::View<int*, typename ExecSpace::memory_space> r("shoal::dem::all_rows", n);
  Kokkos::parallel_for(
      "shoal::dem::iota", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) { r(i) = first + i; });
  return r;
}

/// The reverse plan of the send entries (row send_rows(k) of entry k): for each of the n owned
/// rows, its entries in ascending order (offsets n + 1 and entries), so that the values coming
/// back for a grain's ghost copies are added in the same order whatever the threads do.
template <class ExecSpace, class Rows>
void reverse_plan(const ExecSpace& space, const Rows& send_rows, int n,
                  Kokkos::View<int*, typename ExecSpace::memory_space>& offsets,
                  Kokkos::View<int*, typename ExecSpace::memory_space>& entries) {
  using memory_space = typename ExecSpace::memory_space;
  const int e = static_cast<int>(send_rows.extent(0));
  offsets = Kokkos::View<int*, memory_space>("shoal::dem::reverse_offsets", n + 1);
  entries = Kokkos::View<int*, memory_space>("shoal::dem::reverse_entries", e);
  auto off = offsets;
  auto ent = entries;
  Kokkos::parallel_for(
      "shoal::dem::reverse_count", Kokkos::RangePolicy<ExecSpace>(space, 0, e),
      KOKKOS_LAMBDA(int k) { Kokkos::atomic_add(&off(send_rows(k) + 1), 1); });
  scan_counts(space, off);
  Kokkos::View<int*, memory_space> fill("shoal::dem::reverse_fill", n);
  Kokkos::parallel_for(
      "shoal::dem::reverse_fill", Kokkos::RangePolicy<ExecSpace>(space, 0, e), KOKKOS_LAMBDA(int k) {
        const int i = send_rows(k);
        ent(off(i) + Kokkos::atomic_fetch_add(&fill(i), 1)) = k;
      });
  sort_each_segment(space, off, ent, n);
}

/// v(i, c) += buf(k stride + offset + c) over owned row i's entries k (the reverse plan), for a
/// View of rank 2.
template <class ExecSpace, class View, class Plan, class Buffer>
void add_reverse(const ExecSpace& space, const View& v, const Plan& off, const Plan& ent, const Buffer& buf, int stride,
                 int offset) {
  const int n = static_cast<int>(off.extent(0)) - 1, width = static_cast<int>(v.extent(1));
  Kokkos::parallel_for(
      "shoal::dem::reverse_add", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int i) {
        for (int q = off(i); q < off(i + 1); ++q) {
          const std::size_t at = std::size_t(ent(q)) * std::size_t(stride) + std::size_t(offset);
          for (int c = 0; c < width; ++c) v(i, c) += buf(at + std::size_t(c));
        }
      });
}

/// Forward communication: x (shifted to the image), v, w of each send entry, 9 values each.
template <class ExecSpace, class Particles, class Rows, class Shifts, class Buffer>
void forward_pack(const ExecSpace& space, const Particles& p, const Rows& rows, const Shifts& shift, const Buffer& buf) {
  Kokkos::parallel_for(
      "shoal::dem::forward_pack", Kokkos::RangePolicy<ExecSpace>(space, 0, int(rows.extent(0))), KOKKOS_LAMBDA(int k) {
        const int i = rows(k);
        const std::size_t at = std::size_t(k) * 9;
        for (int a = 0; a < 3; ++a) {
          buf(at + std::size_t(a)) = p.x(i, a) + shift(k, a);
          buf(at + 3 + std::size_t(a)) = p.v(i, a);
          buf(at + 6 + std::size_t(a)) = p.w(i, a);
        }
      });
}

template <class ExecSpace, class Particles, class Buffer>
void forward_unpack(const ExecSpace& space, const Particles& p, int first, int count, const Buffer& recv) {
  Kokkos::parallel_for(
      "shoal::dem::forward_unpack", Kokkos::RangePolicy<ExecSpace>(space, 0, count), KOKKOS_LAMBDA(int k) {
        const std::size_t at = std::size_t(k) * 9;
        for (int a = 0; a < 3; ++a) {
          p.x(first + k, a) = recv(at + std::size_t(a));
          p.v(first + k, a) = recv(at + 3 + std::size_t(a));
          p.w(first + k, a) = recv(at + 6 + std::size_t(a));
        }
      });
}

}  // namespace

template <class ExecSpace>
std::size_t DemSystem<ExecSpace>::global_size() const {
  return static_cast<std::size_t>(parallel::world().sum(static_cast<std::int64_t>(particles_.n)));
}

template <class ExecSpace>
void DemSystem<ExecSpace>::update_cuts() {
  const auto& comm = parallel::world();
  auto& g = dist_.grid;
  const int n = static_cast<int>(particles_.n);
  const bool first = dist_.cuts[0].empty();
  dist_.imbalance = current_imbalance();
  if (!first && dist_.imbalance <= scene_.parallel.rebalance_threshold) return;
  const int bins = 1024;
  for (int a = 0; a < 3; ++a) {
    const double lo = box_.lo[a], hi = box_.lo[a] + box_.length[a];
    if (g.dims[std::size_t(a)] == 1) {
      dist_.cuts[std::size_t(a)] = {lo, hi};
      continue;
    }
    std::vector<double> h = axis_histogram(space_, particles_.x, n, a, lo, hi, bins);
    comm.sum(h.data(), bins);
    dist_.cuts[std::size_t(a)] = parallel::balanced_cuts(h, lo, hi, g.dims[std::size_t(a)], dist_.width);
  }
  if (!first) ++dist_.rebalances;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::redistribute() {
  const auto& comm = parallel::world();
  const int procs = comm.size(), me = comm.rank();
  const int n = static_cast<int>(particles_.n);
  Kokkos::Timer timer;
  wrap_positions(space_, particles_.x, n, box_);  // owned positions back into the box
  const int rebalances_before = dist_.rebalances;
  const bool first = !dist_.built;
  update_cuts();
  std::vector<double> flat_cuts;
  CutTable table;
  for (int a = 0; a < 3; ++a) {
    table.dims[a] = dist_.grid.dims[std::size_t(a)];
    table.start[a] = static_cast<int>(flat_cuts.size());
    const auto& c = dist_.cuts[std::size_t(a)];
    for (std::size_t k = 0; k + 1 < c.size(); ++k)
      if (table.dims[a] > 1 && c[k + 1] - c[k] < dist_.width * (1 - 1e-12))
        throw std::logic_error("shoal::dem: a process box is thinner than the ghost layer");
    flat_cuts.insert(flat_cuts.end(), c.begin(), c.end());
  }
  const auto cuts = to_device<memory_space>(flat_cuts);
  // The local box: this process's box grown by the ghost layer and a skin, open along split axes.
  local_box_ = box_;
  {
    const auto c = dist_.grid.coords(me);
    for (int a = 0; a < 3; ++a) {
      if (table.dims[a] == 1) continue;
      const double lo = dist_.cuts[std::size_t(a)][std::size_t(c[std::size_t(a)])] - dist_.width - list_.skin;
      const double hi = dist_.cuts[std::size_t(a)][std::size_t(c[std::size_t(a)]) + 1] + dist_.width + list_.skin;
      local_box_.set(a, lo, hi - lo, false);
    }
  }
  if (dist_.adjacent.empty()) {
    dist_.adjacent = parallel::adjacent_processes(dist_.grid, me, {box_.periodic[0] != 0, box_.periodic[1] != 0, box_.periodic[2] != 0});
    dist_.near = Kokkos::View<int*, memory_space>("shoal::dem::near_processes", procs);
    auto h = Kokkos::create_mirror_view(dist_.near);
    for (int r : dist_.adjacent) h(r) = 1;
    Kokkos::deep_copy(dist_.near, h);
  }

  // The record of a grain: every per-grain array's row, positions first.
  int stride = 0;
  for_each_grain_array([&](auto& v) { stride += row_width(v); });

  // New arrays of `rows` rows: the first `keep` rows copied, and the old rows `stay` (if any)
  // gathered into rows [stay_at, ...).
  auto resize_all = [&](int rows, int keep, const Kokkos::View<int*, memory_space>& stay, int stay_at) {
    for_each_grain_array([&](auto& v) {
      using V = std::decay_t<decltype(v)>;
      V fresh;
      if constexpr (V::rank_dynamic == 1) fresh = V(v.label(), std::size_t(rows));
      else fresh = V(v.label(), std::size_t(rows), v.extent(1));
      if (stay.extent(0) > 0) gather_rows(space_, v, stay, fresh, stay_at);
      if (keep > 0) {
        const auto range = std::make_pair(0, keep);
        if constexpr (V::rank == 1) Kokkos::deep_copy(space_, Kokkos::subview(fresh, range), Kokkos::subview(v, range));
        else if constexpr (V::rank == 2)
          Kokkos::deep_copy(space_, Kokkos::subview(fresh, range, Kokkos::ALL), Kokkos::subview(v, range, Kokkos::ALL));
        else
          Kokkos::deep_copy(space_, Kokkos::subview(fresh, range, Kokkos::ALL, Kokkos::ALL),
                            Kokkos::subview(v, range, Kokkos::ALL, Kokkos::ALL));
      }
      v = fresh;
    });
  };

  // The springs every row carries (partner id, springs), and, per message received, the
  // spring counts and springs of the rows it brought (device buffers), in row order.
  Kokkos::View<int*, memory_space> carried_off;
  Kokkos::View<double*, memory_space> carried_val;
  using Piece = Kokkos::View<double*, memory_space>;
  std::vector<Piece> count_pieces, spring_pieces;
  std::vector<int> arrived_from(static_cast<std::size_t>(procs));  // grains from each process, last transfer

  // Sends rows[d] (with the image shift shift[d] where given) to each process d, `peers` the
  // processes that may talk (empty: all). A message: [records (grains x stride), spring counts
  // (grains), springs]; its sizes go first, as a header. The rows that arrive are appended
  // after the first `keep` rows, in the order of their senders. Returns how many arrived.
  // Unshifted, this process's own rows are not packed: they are gathered from the old arrays
  // into the new ones at their place in that order.
  using Rows = Kokkos::View<int*, memory_space>;
  using Shifts = Kokkos::View<double* [3], memory_space>;
  auto transfer = [&](const std::vector<Rows>& rows, const std::vector<Shifts>* shift, const std::vector<int>& peers,
                      int keep, bool migration) {
    std::vector<int> header(std::size_t(2 * procs), 0);
    std::vector<Rows> so(static_cast<std::size_t>(procs));
    std::vector<Piece> sv(static_cast<std::size_t>(procs));
    for (int d = 0; d < procs; ++d) {
      const auto& r = rows[std::size_t(d)];
      if (r.extent(0) == 0) continue;
      select_carried(space_, r, carried_off, carried_val, so[std::size_t(d)], sv[std::size_t(d)]);
      header[std::size_t(2 * d)] = int(r.extent(0));
      header[std::size_t(2 * d + 1)] = int(sv[std::size_t(d)].extent(0) / kCarriedWidth);
    }
    const auto in = comm.exchange_counts(header, 2, peers);
    for (int r = 0; r < procs; ++r) arrived_from[std::size_t(r)] = in[std::size_t(2 * r)];
    const bool stay_local = shift == nullptr;
    auto size_of = [&](const std::vector<int>& h, int r) {
      if (stay_local && r == me) return 0;
      return h[std::size_t(2 * r)] * (stride + 1) + h[std::size_t(2 * r + 1)] * kCarriedWidth;
    };
    std::vector<int> send_count(static_cast<std::size_t>(procs)), recv_count(static_cast<std::size_t>(procs));
    std::size_t send_total = 0, recv_total = 0;
    for (int r = 0; r < procs; ++r) {
      send_count[std::size_t(r)] = size_of(header, r);
      recv_count[std::size_t(r)] = size_of(in, r);
      send_total += std::size_t(send_count[std::size_t(r)]);
      recv_total += std::size_t(recv_count[std::size_t(r)]);
    }
    tally_sent(send_count, me, dist_.bytes_sent, dist_.messages_sent);
    Piece out("shoal::dem::grains_out", send_total), arrived("shoal::dem::grains_in", recv_total);
    std::size_t base = 0;
    for (int d = 0; d < procs; ++d) {
      const int m = header[std::size_t(2 * d)];
      if (m == 0 || (stay_local && d == me)) continue;
      const std::size_t records = std::size_t(m) * std::size_t(stride);
      const auto rec = Kokkos::subview(out, std::make_pair(base, base + records));
      int at = 0;
      for_each_grain_array([&](auto& v) {
        pack_rows(space_, v, rows[std::size_t(d)], rec, stride, at);
        at += row_width(v);
      });
      if (shift) shift_packed_positions(space_, rec, (*shift)[std::size_t(d)], stride);
      pack_spring_counts(space_, so[std::size_t(d)],
                         Kokkos::subview(out, std::make_pair(base + records, base + records + std::size_t(m))));
      const auto& springs = sv[std::size_t(d)];
      const std::size_t from = base + records + std::size_t(m);
      if (springs.extent(0) > 0)
        Kokkos::deep_copy(space_, Kokkos::subview(out, std::make_pair(from, from + springs.extent(0))), springs);
      base += std::size_t(send_count[std::size_t(d)]);
    }
    parallel::exchange_views(space_, comm, out, send_count, arrived, recv_count);
    int received = 0, stay_at = keep;
    for (int s = 0; s < procs; ++s) {
      received += in[std::size_t(2 * s)];
      if (s < me) stay_at += in[std::size_t(2 * s)];
    }
    resize_all(keep + received, keep, stay_local ? rows[std::size_t(me)] : Rows(), stay_at);
    int row = keep;
    base = 0;
    for (int s = 0; s < procs; ++s) {
      const int g = in[std::size_t(2 * s)];
      const std::size_t springs = std::size_t(in[std::size_t(2 * s + 1)]) * kCarriedWidth;
      if (g == 0) continue;
      if (stay_local && s == me) {  // gathered above; its springs as selected
        Piece counts("shoal::dem::spring_counts", std::size_t(g));
        pack_spring_counts(space_, so[std::size_t(me)], counts);
        count_pieces.push_back(counts);
        spring_pieces.push_back(sv[std::size_t(me)]);
        row += g;
        continue;
      }
      const std::size_t records = std::size_t(g) * std::size_t(stride);
      const auto rec = Kokkos::subview(arrived, std::make_pair(base, base + records));
      int at = 0;
      for_each_grain_array([&](auto& v) {
        unpack_rows(space_, v, row, g, rec, stride, at);
        at += row_width(v);
      });
      count_pieces.push_back(Kokkos::subview(arrived, std::make_pair(base + records, base + records + std::size_t(g))));
      const std::size_t from = base + records + std::size_t(g);
      spring_pieces.push_back(Kokkos::subview(arrived, std::make_pair(from, from + springs)));
      if (migration && s != me) dist_.migrated += g;
      row += g;
      base += std::size_t(recv_count[std::size_t(s)]);
    }
    return received;
  };

  // Migration: each owned grain (at the first build: each of this process's share of the rows)
  // to the owner of its box. A grain moves less than a skin between builds and every box is a
  // ghost layer wide, so its owner is adjacent, unless the cuts moved (a rebalance) or a grain
  // outran the skin: then, as at the first build, every process may send to every other.
  const auto owner = owners(space_, particles_.x, n, cuts, table);
  carried_springs(space_, list_, particles_.id, iota(space_, n), carried_off, carried_val);
  // Every row is rewritten here anyway: sent in the order of the cells of the local box (the
  // list's binning, deterministic), the grains that stay come out sorted by cell.
  Rows order;
  if (scene_.neighbors.sort_interval > 0) {
    auto owned_only = particles_;
    owned_only.n = std::size_t(n);
    list_.bin(space_, owned_only, local_box_, 2 * max_radius_ + list_.skin);
    order = list_.cell_particles;
    ++reorders_;
  } else {
    order = iota(space_, n);
  }
  std::vector<Rows> leaving(static_cast<std::size_t>(procs));
  const bool everywhere =
      first || dist_.rebalances != rebalances_before || comm.any(any_far(space_, owner, n, dist_.near));
  const std::vector<int> peers = everywhere ? std::vector<int>{} : dist_.adjacent;
  for (int d = 0; d < procs; ++d)
    if (everywhere || std::binary_search(dist_.adjacent.begin(), dist_.adjacent.end(), d))
      leaving[std::size_t(d)] = rows_where(space_, order, owner, n, d);
  const int owned = transfer(leaving, nullptr, peers, 0, !first);
  particles_.n = std::size_t(owned);
  if (first && scene_.neighbors.sort_interval > 0) {
    // The first build's grains came from anywhere: sorted by cell here (no springs yet).
    Kokkos::View<int*, memory_space> old_of_new;
    reorder_by_cell(old_of_new, local_box_);
  }
  // The carried springs of the new owned rows, as a table the ghosts draw from.
  carried_off = offsets_of(space_, count_pieces);
  carried_val = concatenate(space_, spring_pieces);

  // Ghosts: for every adjacent process (this one too, for periodic images), the owned grains
  // within the ghost layer of its box. Their springs go with them only where a ghost's row is
  // listed (a half list whose boundary pairs both processes evaluate).
  const bool ghost_rows_listed = list_.half && !pairs_once_;
  if (!ghost_rows_listed) {
    carried_off = Kokkos::View<int*, memory_space>("shoal::dem::carried_offsets", std::size_t(owned) + 1);
    carried_val = Kokkos::View<double*, memory_space>("shoal::dem::carried_values", 0);
  }
  GhostTest test;
  test.t = table;
  test.width = dist_.width;
  for (int a = 0; a < 3; ++a) {
    test.length[a] = box_.length[a];
    test.wraps[a] = box_.periodic[a] && table.dims[a] > 1;
  }
  std::vector<Rows> entry_rows(static_cast<std::size_t>(procs));
  std::vector<Shifts> entry_shift(static_cast<std::size_t>(procs));
  dist_.send_count.assign(std::size_t(procs), 0);
  int entries = 0;
  for (int d : dist_.adjacent) {
    const auto c = dist_.grid.coords(d);
    for (int a = 0; a < 3; ++a) test.target[a] = c[std::size_t(a)];
    test.self = d == me;
    const int e = ghost_entries(space_, particles_.x, owned, cuts, test, entry_rows[std::size_t(d)],
                                entry_shift[std::size_t(d)]);
    dist_.send_count[std::size_t(d)] = e;
    entries += e;
  }
  // The forward plan: every entry's row and shift, by destination.
  dist_.send_rows = Rows("shoal::dem::send_rows", entries);
  dist_.send_shift = Shifts("shoal::dem::send_shift", entries);
  for (int d = 0, at = 0; d < procs; ++d) {
    const int e = dist_.send_count[std::size_t(d)];
    if (e == 0) continue;
    const auto range = std::make_pair(at, at + e);
    Kokkos::deep_copy(space_, Kokkos::subview(dist_.send_rows, range), entry_rows[std::size_t(d)]);
    Kokkos::deep_copy(space_, Kokkos::subview(dist_.send_shift, range, Kokkos::ALL), entry_shift[std::size_t(d)]);
    at += e;
  }
  const int ghosts = transfer(entry_rows, &entry_shift, dist_.adjacent, owned, false);
  dist_.recv_count = arrived_from;
  n_local_ = std::size_t(owned + ghosts);
  dist_.ghost_rows = iota(space_, ghosts, owned);
  if (pairs_once_) reverse_plan(space_, dist_.send_rows, owned, dist_.reverse_offsets, dist_.reverse_entries);
  // Carried springs of all local rows: the owned rows' table, then the ghosts'.
  carried_off = offsets_of(space_, count_pieces);
  carried_val = concatenate(space_, spring_pieces);
  times_.redistribute += timer.seconds();

  // The list over owned and ghost rows, its springs found again by partner id.
  x_at_build_ = Kokkos::View<float* [3], memory_space>("shoal::dem::position_at_build", n_local_);
  auto all = particles_;
  all.n = n_local_;
  list_.entries = 0;
  list_.offsets = typename NeighborList<ExecSpace>::int_view();
  list_.owned_rows = owned;
  list_.ghost_rows = ghost_rows_listed;
  list_.build(space_, all, local_box_, max_radius_, Kokkos::View<int*, memory_space>());
  load_carried_springs(space_, list_, particles_.id, static_cast<int>(n_local_), carried_off, carried_val);
  ++layout_generation_;
  dist_.built = true;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::refresh_ghosts() {
  const auto& comm = parallel::world();
  const int me = comm.rank();
  const int entries = static_cast<int>(dist_.send_rows.extent(0));
  constexpr int stride = 9;  // x (shifted), v, w
  const int ghosts = static_cast<int>(n_local_ - particles_.n);
  keep_size(dist_.forward_out, std::size_t(entries) * stride, "shoal::dem::forward_out");
  keep_size(dist_.forward_in, std::size_t(ghosts) * stride, "shoal::dem::forward_in");
  forward_pack(space_, particles_, dist_.send_rows, dist_.send_shift, dist_.forward_out);
  const std::vector<int> send = scaled(dist_.send_count, stride), recv = scaled(dist_.recv_count, stride);
  tally_sent(send, me, dist_.bytes_sent, dist_.messages_sent);
  parallel::exchange_views(space_, comm, dist_.forward_out, send, dist_.forward_in, recv);
  forward_unpack(space_, particles_, static_cast<int>(particles_.n), ghosts, dist_.forward_in);
}

template <class ExecSpace>
template <class... Views>
void DemSystem<ExecSpace>::reverse_sum(const Views&... v) {
  const auto& comm = parallel::world();
  const int me = comm.rank();
  const int ghosts = static_cast<int>(n_local_ - particles_.n);
  const int entries = static_cast<int>(dist_.send_rows.extent(0));
  const int stride = (row_width(v) + ...);
  keep_size(dist_.reverse_out, std::size_t(ghosts) * std::size_t(stride), "shoal::dem::reverse_out");
  keep_size(dist_.reverse_in, std::size_t(entries) * std::size_t(stride), "shoal::dem::reverse_in");
  int at = 0;
  ((pack_rows(space_, v, dist_.ghost_rows, dist_.reverse_out, stride, at), at += row_width(v)), ...);
  // The ghosts go back to the processes they came from (recv_count), the owners' entries come
  // back in the order of send_rows (send_count).
  const std::vector<int> send = scaled(dist_.recv_count, stride), recv = scaled(dist_.send_count, stride);
  tally_sent(send, me, dist_.bytes_sent, dist_.messages_sent);
  parallel::exchange_views(space_, comm, dist_.reverse_out, send, dist_.reverse_in, recv);
  at = 0;
  ((add_reverse(space_, v, dist_.reverse_offsets, dist_.reverse_entries, dist_.reverse_in, stride, at),
    at += row_width(v)),
   ...);
}

template <class ExecSpace>
void DemSystem<ExecSpace>::sum_ghost_forces() {
  reverse_sum(particles_.f, particles_.t);
}

template <class ExecSpace>
void DemSystem<ExecSpace>::sum_ghost_rows(const Kokkos::View<double* [6], memory_space>& s) {
  if (!boundary_pairs_once()) throw std::logic_error("shoal::dem: sum_ghost_rows without boundary_pairs = \"once\"");
  reverse_sum(s);
}

#define SHOAL_INSTANTIATE_DEM_DISTRIBUTION(SPACE)                   \
  template std::size_t DemSystem<SPACE>::global_size() const;       \
  template void DemSystem<SPACE>::update_cuts();                    \
  template void DemSystem<SPACE>::redistribute();                   \
  template void DemSystem<SPACE>::refresh_ghosts();                 \
  template void DemSystem<SPACE>::sum_ghost_forces();               \
  template void DemSystem<SPACE>::sum_ghost_rows(const Kokkos::View<double* [6], SPACE::memory_space>&);
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM_DISTRIBUTION)

}  // namespace shoal::dem
