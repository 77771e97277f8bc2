// The grain-grain contact pass: every list row's contact forces and torques added to the
// grains' f and t (which the wall pass started). The strategy is the backend's, chosen at
// compile time from the execution space:
//   host execution (host/): a half list in two slab phases (no atomics, no per-thread force
//     copies) where the slabs allow, otherwise through a ScatterView (per-thread copies); a
//     full list row by row; the rows in lanes (host/lane_rows.hpp) where the law allows.
//   devices: a full list row by row (no atomics), or a half list through an atomic
//     ScatterView when the scene asks for one (neighbors.force_list = "half").
#pragma once

#include <algorithm>

#include <Kokkos_Core.hpp>
#include <Kokkos_ScatterView.hpp>

#include "dem/contacts/contact_rows.hpp"
#include "dem/contacts/host/lane_rows.hpp"

namespace shoal::dem {

/// The half list's ScatterView over f and t, kept between steps (per-thread copies on CPUs
/// are large) and re-made only when reordering replaced the arrays it wraps.
template <class ExecSpace>
struct ContactScatter {
  using memory_space = typename ExecSpace::memory_space;
  using vector_scatter = Kokkos::Experimental::ScatterView<
      double* [3], typename Kokkos::View<double* [3], memory_space>::array_layout, ExecSpace>;
  vector_scatter f, t;
  int generation = 0;  // the row layout f and t were made for (0: none)
  void release() {
    f = vector_scatter();
    t = vector_scatter();
    generation = 0;
  }
};

struct ContactPassChoice {
  bool slab_phases = true;  // host half lists: phases where the slabs allow
  bool lanes = true;        // host rows: lanes where the law allows
  /// Host half lists without slabs on one thread: every row in one pass writing partners
  /// directly (one thread cannot race itself) instead of through a ScatterView. Distributed
  /// runs, whose ghost rows keep the rows out of cell order (one process keeps its old path).
  bool one_thread_direct = false;
};

struct ContactPassTaken {
  bool phased = false;  // the half list ran in slab phases
  bool lanes = false;   // the rows ran in lanes
};

/// rows.rows() over work item `item` of `per_item` rows among n.
template <class Rows, class Partner, class Commit>
KOKKOS_INLINE_FUNCTION void rows_of_item(const Rows& rows, int item, int per_item, int n, Partner& partner,
                                         Commit&& commit) {
  const int begin = item * per_item;
  rows.rows(begin, begin + per_item < n ? begin + per_item : n, partner, commit);
}

/// A half list through the ScatterView: Newton's third law in per-thread copies (host) or
/// atomics (devices), `per_item` rows per work item.
template <class ExecSpace, class Rows>
void contacts_half_scatter(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p, const Rows& rows,
                           int per_item, ContactScatter<ExecSpace>& scatter, int layout_generation) {
  using vector_scatter = typename ContactScatter<ExecSpace>::vector_scatter;
  const int n = static_cast<int>(p.n);
  if (scatter.generation != layout_generation) {
    scatter.f = vector_scatter(p.f);
    scatter.t = vector_scatter(p.t);
    scatter.generation = layout_generation;
  }
  // reset_except keeps the wall and gravity forces already in f and t.
  scatter.f.reset_except(p.f);
  scatter.t.reset_except(p.t);
  auto f_scatter = scatter.f;
  auto t_scatter = scatter.t;
  const int items = (n + per_item - 1) / per_item;
  Kokkos::parallel_for(
      "shoal::dem::contacts_half", Kokkos::RangePolicy<ExecSpace>(space, 0, items), KOKKOS_LAMBDA(int item) {
        auto fa = f_scatter.access();
        auto ta = t_scatter.access();
        const AddToGrain<decltype(fa)&, decltype(ta)&> sums{fa, ta};
        auto reaction = [&](int j, const PairResult& r) { sums.react(j, r); };
        rows_of_item(rows, item, per_item, n, reaction, sums);
      });
  Kokkos::Experimental::contribute(p.f, f_scatter);
  Kokkos::Experimental::contribute(p.t, t_scatter);
}

/// A full list: every grain sums its own contacts, no atomics.
template <class ExecSpace, class Rows>
void contacts_full(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p, const Rows& rows,
                   int per_item) {
  const int n = static_cast<int>(p.n);
  const AddToGrain<decltype(p.f), decltype(p.t)> own{p.f, p.t};
  const int items = (n + per_item - 1) / per_item;
  Kokkos::parallel_for(
      "shoal::dem::contacts_full", Kokkos::RangePolicy<ExecSpace>(space, 0, items), KOKKOS_LAMBDA(int item) {
        auto nothing = [](int, const PairResult&) {};
        rows_of_item(rows, item, per_item, n, nothing, own);
      });
}

/// Host half list in slab phases: slabs of grains along one axis (NeighborList::slabs) write
/// only their own grains and their neighbour slabs' edges, so slabs of one parity run at
/// once: two phases, no atomics and no per-thread force copies.
template <class ExecSpace, class Rows>
void contacts_half_phased(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p,
                          const NeighborList<ExecSpace>& list, const Rows& rows, int slabs) {
  const AddToGrain<decltype(p.f), decltype(p.t)> own{p.f, p.t};
  const auto slab_start = list.slab_start;
  for (int colour = 0; colour < 2; ++colour) {
    const int count = (slabs - colour + 1) / 2;
    Kokkos::parallel_for(
        "shoal::dem::contacts_half_phased",
        Kokkos::RangePolicy<ExecSpace, Kokkos::Schedule<Kokkos::Dynamic>>(space, 0, count), KOKKOS_LAMBDA(int m) {
          const int s = 2 * m + colour;
          auto reaction = [&](int j, const PairResult& r) { own.react(j, r); };
          rows.rows(slab_start(s), slab_start(s + 1), reaction, own);
        });
  }
}

/// One thread: every row in one pass, reactions written straight into the partners.
template <class ExecSpace, class Rows>
void contacts_half_direct(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p, const Rows& rows,
                          int n) {
  const AddToGrain<decltype(p.f), decltype(p.t)> own{p.f, p.t};
  Kokkos::parallel_for(
      "shoal::dem::contacts_half_direct", Kokkos::RangePolicy<ExecSpace>(space, 0, 1), KOKKOS_LAMBDA(int) {
        auto reaction = [&](int j, const PairResult& r) { own.react(j, r); };
        rows.rows(0, n, reaction, own);
      });
}

/// The host strategy with the rows `rows` (scalar or lanes).
template <class ExecSpace, class Rows>
bool host_contact_rows(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p,
                       const NeighborList<ExecSpace>& list, const Rows& rows, int per_item, bool slab_phases,
                       ContactScatter<ExecSpace>& scatter, int layout_generation, bool one_thread_direct = false) {
  const int n = static_cast<int>(p.n);
  // Phases need the grains in cell order at this build (slabs > 0) and a slab per thread in
  // each phase; otherwise the ScatterView.
  int slabs = 0;
  if (list.half && slab_phases && n > 0) {
    const int threads = std::max(1, static_cast<int>(space.concurrency()));
    if (threads == 1 || list.slabs >= 2 * threads) slabs = list.slabs;
  }
  if (slabs > 0) {
    if (scatter.generation != 0) scatter.release();  // the per-thread copies of an earlier fallback
    contacts_half_phased(space, p, list, rows, slabs);
    return true;
  }
  if (list.half && one_thread_direct && space.concurrency() == 1) {
    if (scatter.generation != 0) scatter.release();
    contacts_half_direct(space, p, rows, n);
    return true;
  }
  if (list.half) contacts_half_scatter(space, p, rows, per_item, scatter, layout_generation);
  else contacts_full(space, p, rows, per_item);
  return false;
}

/// Adds the contacts of every row of `list` (evaluated by `sweep`) to p.f and p.t.
template <class ExecSpace>
ContactPassTaken contact_pass(const ExecSpace& space, ParticleSet<typename ExecSpace::memory_space>& p,
                              const NeighborList<ExecSpace>& list, const ContactSweep<typename ExecSpace::memory_space>& sweep,
                              const ContactPassChoice& choice, ContactScatter<ExecSpace>& scatter,
                              int layout_generation) {
  using memory_space = typename ExecSpace::memory_space;
  ContactPassTaken taken;
  if constexpr (Kokkos::SpaceAccessibility<ExecSpace, Kokkos::HostSpace>::accessible) {
    // Host execution. Lanes: 64 rows per work item, enough for the lanes to fill across rows.
    taken.lanes = choice.lanes && lanes_apply(sweep.law);
    if (!taken.lanes) {
      taken.phased = host_contact_rows(space, p, list, sweep, 1, choice.slab_phases, scatter, layout_generation,
                                       choice.one_thread_direct);
    } else if (list.half) {
      const LaneRows<memory_space, true> rows(sweep);
      taken.phased = host_contact_rows(space, p, list, rows, 64, choice.slab_phases, scatter, layout_generation,
                                       choice.one_thread_direct);
    } else {
      const LaneRows<memory_space, false> rows(sweep);
      taken.phased = host_contact_rows(space, p, list, rows, 64, choice.slab_phases, scatter, layout_generation,
                                       choice.one_thread_direct);
    }
  } else {
    (void)choice;
    if (list.half) contacts_half_scatter(space, p, sweep, 1, scatter, layout_generation);
    else contacts_full(space, p, sweep, 1);
  }
  return taken;
}

}  // namespace shoal::dem
