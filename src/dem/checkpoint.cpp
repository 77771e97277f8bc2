// DemSystem's checkpoint and packing springs: what a restart needs to go on bit for bit,
// and the contact springs a packing file carries between runs.
#include <stdexcept>
#include <type_traits>
#include <unordered_map>

#include "dem/dem_system.hpp"
#include "kernels/kokkos_compat.hpp"
#include "io/checkpoint_views.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {

template <class ExecSpace>
io::ContactTable DemSystem<ExecSpace>::contact_springs() {
  synchronize();
  auto off = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.offsets);
  auto nbr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.neighbors);
  auto hist = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.history);
  auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
  io::ContactTable table;
  const int n = static_cast<int>(particles_.n);
  for (int i = 0; i < n && off.extent(0) > std::size_t(n); ++i)
    for (int k = off(i); k < off(i + 1); ++k) {
      if (!neighbor_touching(nbr(k))) continue;
      const int j = neighbor_index(nbr(k));
      if (!list_.half && id(i) > id(j)) continue;  // a full list holds the pair twice
      const double sign = id(i) < id(j) ? 1.0 : -1.0;
      table.ids.insert(table.ids.end(), {std::min(id(i), id(j)), std::max(id(i), id(j))});
      table.spring.insert(table.spring.end(), {sign * hist(k, 0), sign * hist(k, 1), sign * hist(k, 2)});
    }
  return table;
}

template <class ExecSpace>
std::size_t DemSystem<ExecSpace>::seed_contact_springs(const io::ContactTable& table) {
  std::unordered_map<std::int64_t, int> row_of;  // global id -> row
  auto id = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
  const int n = static_cast<int>(local_size());  // a distributed run's ghost rows hold springs too
  row_of.reserve(std::size_t(n));
  for (int i = 0; i < n; ++i) row_of[id(i)] = i;
  auto off = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.offsets);
  auto nbr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.neighbors);
  auto hist = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), list_.history);
  if (off.extent(0) <= std::size_t(n)) return 0;
  std::size_t loaded = 0;
  // Puts spring s (of the grain in row a relative to the one in row b) into row a's entry
  // for b; false when the list holds no such entry.
  auto put = [&](int a, int b, double s0, double s1, double s2) {
    for (int k = off(a); k < off(a + 1); ++k)
      if (neighbor_index(nbr(k)) == b) {
        nbr(k) = ~b;
        hist(k, 0) = float(s0);
        hist(k, 1) = float(s1);
        hist(k, 2) = float(s2);
        return true;
      }
    return false;
  };
  for (std::size_t c = 0; c < table.size(); ++c) {
    const auto ia = row_of.find(table.ids[2 * c]), ib = row_of.find(table.ids[2 * c + 1]);
    if (ia == row_of.end() || ib == row_of.end()) continue;
    const double* s = &table.spring[3 * c];
    bool found = put(ia->second, ib->second, s[0], s[1], s[2]);
    found = put(ib->second, ia->second, -s[0], -s[1], -s[2]) || found;  // the other row (full list)
    loaded += found;
  }
  Kokkos::deep_copy(list_.neighbors, nbr);
  Kokkos::deep_copy(list_.history, hist);
  compute_forces(false);  // the forces of the next kick with these springs
  return loaded;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::save_clock_and_walls(io::Checkpoint& c) const {
  c.set("dem.time", time_);
  c.set_int("dem.steps", steps_);
  c.set_int("dem.rebuilds", rebuilds_);
  c.set_int("dem.reorders", reorders_);
  std::vector<double> walls;
  for (const auto& w : host_walls_) walls.insert(walls.end(), {w.position, w.drift[w.axis]});
  c.reals["dem.wall_positions"] = walls;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::restore_clock_and_walls(const io::Checkpoint& c) {
  time_ = c.real("dem.time");
  steps_ = c.integer("dem.steps");
  rebuilds_ = static_cast<int>(c.integer("dem.rebuilds"));
  reorders_ = static_cast<int>(c.integer("dem.reorders"));
  if (c.has("dem.wall_positions")) {
    const auto& wp = c.array("dem.wall_positions");
    for (std::size_t k = 0; k < host_walls_.size() && 2 * k + 1 < wp.size(); ++k)
      move_wall(int(k), wp[2 * k], wp[2 * k + 1]);
  }
}

template <class ExecSpace>
void DemSystem<ExecSpace>::save_state(io::Checkpoint& c) {
  if (distributed_) {
    save_portable(c);
    return;
  }
  synchronize();
  save_clock_and_walls(c);
  c.reals["dem.x"] = io::flat_reals(particles_.x);
  c.reals["dem.v"] = io::flat_reals(particles_.v);
  c.reals["dem.w"] = io::flat_reals(particles_.w);
  c.reals["dem.radius"] = io::flat_reals(particles_.radius);
  c.ints["dem.id"] = io::flat_ints(particles_.id);
  c.ints["dem.list.offsets"] = io::flat_ints(list_.offsets);
  c.ints["dem.list.neighbors"] = io::flat_ints(list_.neighbors);
  c.reals["dem.list.history"] = io::flat_reals(list_.history);
  c.reals["dem.f"] = io::flat_reals(particles_.f);
  c.reals["dem.t"] = io::flat_reals(particles_.t);
  const auto wall_force = Kokkos::subview(wall_sums_, std::make_pair(std::size_t(0), 3 * host_walls_.size()));
  c.reals["dem.wall_force"] = io::flat_reals(wall_force);
  c.reals["dem.wall_history"] = io::flat_reals(wall_history_);
  if (rolling_springs_) {
    c.reals["dem.list.rolling_history"] = io::flat_reals(list_.rolling_history);
    c.reals["dem.wall_rolling_history"] = io::flat_reals(wall_rolling_);
  }
  c.ints["dem.wall_mask"] = io::flat_ints(wall_mask_);
  // What a restart needs to go on bit for bit: the build positions the rebuild test compares
  // with, and the slabs of the phased force pass (the rows, list and springs are above).
  c.reals["dem.x_at_build"] = io::flat_reals(x_at_build_);
  c.set_int("dem.list.slabs", list_.slabs);
  if (list_.slabs > 0) c.ints["dem.list.slab_start"] = io::flat_ints(list_.slab_start);
  if (grouped_) {
    c.ints["dem.group"] = io::flat_ints(group_);
    c.reals["dem.group_motion"] = {motion_.velocity[0], motion_.velocity[1], motion_.velocity[2],
                                   motion_.backing ? 1.0 : 0.0, double(motion_.axis), motion_.backing_at};
  }
  if (hydro_enabled_) {
    c.reals["dem.hydro.force"] = io::flat_reals(hydro_.force);
    c.reals["dem.hydro.fluid_velocity"] = io::flat_reals(hydro_.fluid_velocity);
    c.reals["dem.hydro.drag"] = io::flat_reals(hydro_.drag);
    c.reals["dem.hydro.impulse"] = io::flat_reals(hydro_.impulse);
    c.reals["dem.hydro.fluid_fraction"] = io::flat_reals(hydro_.fluid_fraction);
  }
}

// A distributed run's checkpoint: every process's grains on the first (rows in rank order) with
// their per-grain state, and the grain-grain springs as a table by global ids (each pair from
// the process owning the row that holds it, so once). It restarts on any process count: each
// process takes its grains by id and loads the springs of the pairs its list holds. The list
// is built anew, so the restarted run goes on to round-off, not bit for bit.
template <class ExecSpace>
void DemSystem<ExecSpace>::save_portable(io::Checkpoint& c) {
  synchronize();
  const auto& comm = parallel::world();
  save_clock_and_walls(c);
  c.set_int("dem.portable", 1);
  const auto owned = std::make_pair(std::size_t(0), particles_.n);
  auto rows3 = [&](const auto& v) { return comm.gather(io::flat_reals(Kokkos::subview(v, owned, Kokkos::ALL))); };
  c.reals["dem.x"] = rows3(particles_.x);
  c.reals["dem.v"] = rows3(particles_.v);
  c.reals["dem.w"] = rows3(particles_.w);
  c.reals["dem.f"] = rows3(particles_.f);
  c.reals["dem.t"] = rows3(particles_.t);
  c.reals["dem.radius"] = comm.gather(io::flat_reals(Kokkos::subview(particles_.radius, owned)));
  c.ints["dem.id"] = comm.gather(io::flat_ints(Kokkos::subview(particles_.id, owned)));
  c.ints["dem.wall_mask"] = comm.gather(io::flat_ints(Kokkos::subview(wall_mask_, owned)));
  c.reals["dem.wall_history"] =
      comm.gather(io::flat_reals(Kokkos::subview(wall_history_, owned, Kokkos::ALL, Kokkos::ALL)));
  if (rolling_springs_)
    c.reals["dem.wall_rolling_history"] =
        comm.gather(io::flat_reals(Kokkos::subview(wall_rolling_, owned, Kokkos::ALL, Kokkos::ALL)));
  if (hydro_enabled_) {  // a coupled run's per-grain fields, rows as dem.id
    c.reals["dem.hydro.force"] = rows3(hydro_.force);
    c.reals["dem.hydro.fluid_velocity"] = rows3(hydro_.fluid_velocity);
    c.reals["dem.hydro.drag"] = comm.gather(io::flat_reals(Kokkos::subview(hydro_.drag, owned)));
    c.reals["dem.hydro.impulse"] = rows3(hydro_.impulse);
    c.reals["dem.hydro.fluid_fraction"] = comm.gather(io::flat_reals(Kokkos::subview(hydro_.fluid_fraction, owned)));
  }
  const auto springs = contact_springs();
  c.ints["dem.springs.ids"] = comm.gather(springs.ids);
  c.reals["dem.springs.values"] = comm.gather(springs.spring);
  {
    const auto wall_force = wall_forces();  // summed over processes
    std::vector<double> flat;
    for (const auto& f : wall_force) flat.insert(flat.end(), f.begin(), f.end());
    c.reals["dem.wall_force"] = flat;
  }
}

template <class ExecSpace>
void DemSystem<ExecSpace>::restore_portable(const io::Checkpoint& c) {
  restore_clock_and_walls(c);
  // The checkpoint's row of every id, and this process's local rows (owned and ghosts) by id.
  const auto& ids = c.int_array("dem.id");
  std::unordered_map<std::int64_t, std::size_t> saved_row;
  saved_row.reserve(ids.size());
  for (std::size_t k = 0; k < ids.size(); ++k) saved_row[ids[k]] = k;
  const int rows = static_cast<int>(local_size());
  auto hid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
  std::vector<std::size_t> from(static_cast<std::size_t>(rows));
  for (int i = 0; i < rows; ++i) {
    const auto it = saved_row.find(hid(i));
    if (it == saved_row.end()) throw std::runtime_error("shoal::io: checkpoint and system grains differ (ids)");
    from[std::size_t(i)] = it->second;
  }
  // Per-grain arrays of width w per row, row i from the checkpoint's row from[i].
  auto fill = [&](auto& view, const auto& flat, int width) {
    using V = std::decay_t<decltype(view)>;
    using T = typename V::non_const_value_type;
    auto h = Kokkos::create_mirror_view(view);
    if (flat.size() != ids.size() * std::size_t(width)) throw std::runtime_error("shoal::io: checkpoint array size");
    for (int i = 0; i < rows; ++i)
      for (int q = 0; q < width; ++q) {
        const T value = static_cast<T>(flat[from[std::size_t(i)] * std::size_t(width) + std::size_t(q)]);
        if constexpr (V::rank == 1) h(i) = value;
        else if constexpr (V::rank == 2) h(i, q) = value;
        else h(i, q / 3, q % 3) = value;
      }
    Kokkos::deep_copy(view, h);
  };
  fill(particles_.f, c.array("dem.f"), 3);
  fill(particles_.t, c.array("dem.t"), 3);
  const int nw = static_cast<int>(host_walls_.size());
  fill(wall_history_, c.array("dem.wall_history"), 3 * nw);
  fill(wall_mask_, c.int_array("dem.wall_mask"), 1);
  if (rolling_springs_ && c.has("dem.wall_rolling_history")) fill(wall_rolling_, c.array("dem.wall_rolling_history"), 3 * nw);
  if (hydro_enabled_ && c.has("dem.hydro.drag")) {
    fill(hydro_.force, c.array("dem.hydro.force"), 3);
    fill(hydro_.fluid_velocity, c.array("dem.hydro.fluid_velocity"), 3);
    fill(hydro_.drag, c.array("dem.hydro.drag"), 1);
    fill(hydro_.impulse, c.array("dem.hydro.impulse"), 3);
    fill(hydro_.fluid_fraction, c.array("dem.hydro.fluid_fraction"), 1);
  }
  // The grain-grain springs: the table of a portable checkpoint, or the list of a
  // one-process one (its rows are those of dem.id).
  io::ContactTable table;
  if (c.has("dem.springs.ids")) {
    table.ids = c.int_array("dem.springs.ids");
    table.spring = c.array("dem.springs.values");
  } else {
    const auto& off = c.int_array("dem.list.offsets");
    const auto& nbr = c.int_array("dem.list.neighbors");
    const auto& hist = c.array("dem.list.history");
    for (std::size_t i = 0; i + 1 < off.size(); ++i)
      for (auto k = off[i]; k < off[i + 1]; ++k) {
        const auto code = nbr[std::size_t(k)];
        if (code >= 0) continue;  // not touching
        const std::size_t j = std::size_t(~code);
        const auto a = ids[i], b = ids[j];
        if (a > b) continue;  // a full list holds the pair twice
        const double sign = a < b ? 1.0 : -1.0;
        table.ids.insert(table.ids.end(), {std::min(a, b), std::max(a, b)});
        for (int q = 0; q < 3; ++q) table.spring.push_back(sign * hist[3 * std::size_t(k) + std::size_t(q)]);
      }
  }
  seed_contact_springs(table);  // and the forces of the next kick with them
}

template <class ExecSpace>
HostParticles DemSystem<ExecSpace>::checkpoint_particles(const io::Checkpoint& c) {
  HostParticles h;
  const auto& id = c.int_array("dem.id");
  h.resize(id.size());
  h.position = c.array("dem.x");
  h.velocity = c.array("dem.v");
  h.angular_velocity = c.array("dem.w");
  h.radius = c.array("dem.radius");
  h.id = id;
  if (h.position.size() != 3 * id.size() || h.radius.size() != id.size())
    throw std::runtime_error("shoal::io: checkpoint particle arrays disagree in size");
  return h;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::restore_state(const io::Checkpoint& c) {
  if (distributed_ || c.has("dem.portable")) {
    restore_portable(c);
    return;
  }
  const auto& saved_id = c.int_array("dem.id");
  const int n = static_cast<int>(particles_.n);
  if (static_cast<int>(saved_id.size()) != n)
    throw std::runtime_error("shoal::io: the checkpoint holds another number of grains than the system");
  restore_clock_and_walls(c);
  // The run is continued exactly: the grains go back to the checkpoint's rows (the
  // constructor sorted them by cell now, the run had them in the order of its last reorder)
  // and keep its list, springs, build positions and slabs, so every sum runs in the same
  // order as in the run that wrote it. Row k of the checkpoint is our grain of its id.
  {
    std::unordered_map<std::int64_t, int> our_row;
    our_row.reserve(saved_id.size());
    auto hid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
    for (int k = 0; k < n; ++k) our_row[hid(k)] = k;
    Kokkos::View<int*, memory_space> ours_of_saved("shoal::dem::restart_rows", n);
    auto hmap = Kokkos::create_mirror_view(ours_of_saved);
    for (int k = 0; k < n; ++k) {
      const auto it = our_row.find(saved_id[std::size_t(k)]);
      if (it == our_row.end()) throw std::runtime_error("shoal::io: checkpoint and system grains differ (ids)");
      hmap(k) = it->second;
    }
    Kokkos::deep_copy(ours_of_saved, hmap);
    apply_row_map(ours_of_saved);  // rows now those of the checkpoint
  }
  // The checkpoint's list (its rows) becomes the "old" list a rebuild carries springs from.
  const auto& offsets = c.int_array("dem.list.offsets");
  const auto& neighbors = c.int_array("dem.list.neighbors");
  list_.offsets = typename NeighborList<ExecSpace>::int_view("shoal::dem::neighbor_offsets", offsets.size());
  list_.neighbors = typename NeighborList<ExecSpace>::int_view("shoal::dem::neighbors", neighbors.size());
  list_.history = typename NeighborList<ExecSpace>::history_view("shoal::dem::contact_history", neighbors.size());
  io::fill_from(list_.offsets, offsets, "dem.list.offsets");
  io::fill_from(list_.neighbors, neighbors, "dem.list.neighbors");
  io::fill_from(list_.history, c.array("dem.list.history"), "dem.list.history");
  // Rolling springs: carried when the checkpoint has them, zero otherwise (a run that
  // switches the rolling model on at a restart starts its springs unloaded).
  const bool saved_rolling = rolling_springs_ && c.has("dem.list.rolling_history");
  list_.rolling_history = typename NeighborList<ExecSpace>::history_view(
      "shoal::dem::rolling_history", rolling_springs_ ? neighbors.size() : 0);  // zeros unless saved
  if (saved_rolling) io::fill_from(list_.rolling_history, c.array("dem.list.rolling_history"), "dem.list.rolling_history");
  list_.entries = static_cast<int>(neighbors.size());
  io::fill_from(x_at_build_, c.array("dem.x_at_build"), "dem.x_at_build");
  mark_near_walls();
  list_.slabs = static_cast<int>(c.integer("dem.list.slabs"));
  if (list_.slabs > 0) {
    const auto& ss = c.int_array("dem.list.slab_start");
    list_.slab_start = typename NeighborList<ExecSpace>::int_view("shoal::dem::slab_start", ss.size());
    io::fill_from(list_.slab_start, ss, "dem.list.slab_start");
  }
  // Per-grain arrays, in the checkpoint's rows (ours now), into fresh views.
  auto restore_rows = [&](auto& view, const std::string& key, bool integer) {
    using V = std::decay_t<decltype(view)>;
    V tmp;
    if constexpr (V::rank == 1) tmp = V(view.label(), view.extent(0));
    else if constexpr (V::rank_dynamic == 2) tmp = V(view.label(), view.extent(0), view.extent(1));
    else tmp = V(view.label(), view.extent(0));
    if (integer) io::fill_from(tmp, c.int_array(key), key);
    else io::fill_from(tmp, c.array(key), key);
    view = tmp;
  };
  restore_rows(wall_history_, "dem.wall_history", false);
  if (rolling_springs_ && c.has("dem.wall_rolling_history"))
    restore_rows(wall_rolling_, "dem.wall_rolling_history", false);
  else if (rolling_springs_)
    Kokkos::deep_copy(space_, wall_rolling_, 0.0f);  // the constructor's force pass loaded them
  restore_rows(wall_mask_, "dem.wall_mask", true);
  if (c.has("dem.group")) {
    group_ = Kokkos::View<int*, memory_space>("shoal::dem::group", particles_.n);
    restore_rows(group_, "dem.group", true);
    grouped_ = true;
    const auto& m = c.array("dem.group_motion");
    if (m.size() != 6) throw std::runtime_error("shoal::io: dem.group_motion has the wrong size");
    for (int a = 0; a < 3; ++a) motion_.velocity[a] = m[std::size_t(a)];
    motion_.backing = m[3] > 0.5;
    motion_.axis = int(m[4]);
    motion_.backing_at = m[5];
  }
  if (hydro_enabled_ && c.has("dem.hydro.drag")) {
    restore_rows(hydro_.force, "dem.hydro.force", false);
    restore_rows(hydro_.fluid_velocity, "dem.hydro.fluid_velocity", false);
    restore_rows(hydro_.drag, "dem.hydro.drag", false);
    restore_rows(hydro_.impulse, "dem.hydro.impulse", false);
    restore_rows(hydro_.fluid_fraction, "dem.hydro.fluid_fraction", false);
  }
  // The forces of the last evaluation, as they were (re-evaluating would advance the springs).
  restore_rows(particles_.f, "dem.f", false);
  restore_rows(particles_.t, "dem.t", false);
  io::fill_from(Kokkos::subview(wall_sums_, std::make_pair(std::size_t(0), 3 * host_walls_.size())),
                c.array("dem.wall_force"), "dem.wall_force");
  velocities_lag_ = false;
  ++layout_generation_;  // the per-thread scatter copies follow the new arrays
}

#define SHOAL_INSTANTIATE_DEM_CHECKPOINT(SPACE)                                        \
  template io::ContactTable DemSystem<SPACE>::contact_springs();                       \
  template std::size_t DemSystem<SPACE>::seed_contact_springs(const io::ContactTable&); \
  template void DemSystem<SPACE>::save_state(io::Checkpoint&);                         \
  template HostParticles DemSystem<SPACE>::checkpoint_particles(const io::Checkpoint&); \
  template void DemSystem<SPACE>::restore_state(const io::Checkpoint&);              \
  template void DemSystem<SPACE>::save_portable(io::Checkpoint&);                   \
  template void DemSystem<SPACE>::save_clock_and_walls(io::Checkpoint&) const;      \
  template void DemSystem<SPACE>::restore_clock_and_walls(const io::Checkpoint&);   \
  template void DemSystem<SPACE>::restore_portable(const io::Checkpoint&);
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM_CHECKPOINT)

}  // namespace shoal::dem
