// The DEM engine: particles, walls, neighbour list, contact forces and the
// time integrator, on one Kokkos execution space.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Kokkos_Core.hpp>
#include <Kokkos_ScatterView.hpp>

#include "core/scene.hpp"
#include "dem/box.hpp"
#include "dem/contacts/contact_pass.hpp"
#include "dem/neighbor_list.hpp"
#include "dem/particle_set.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5_io.hpp"
#include "kernels/contact/wall.hpp"
#include "parallel/communicator.hpp"
#include "parallel/decomposition.hpp"

namespace shoal::dem {

/// Reductions over the whole system, taken at log times.
struct Diagnostics {
  double kinetic_translational = 0;  // [J]
  double kinetic_rotational = 0;     // [J]
  double potential_gravity = 0;      // [J], relative to the origin
  double potential_elastic = 0;      // [J], normal springs of grain and wall contacts
  double coordination = 0;           // mean contacts per grain (walls excluded)
  double max_overlap_ratio = 0;      // largest overlap / smaller radius
  std::int64_t contacts = 0;
  double max_speed = 0;
  std::vector<std::array<double, 3>> wall_force;  // total force on each wall [N]
  double kinetic() const { return kinetic_translational + kinetic_rotational; }
  double total_energy() const {
    return kinetic_translational + kinetic_rotational + potential_gravity + potential_elastic;
  }
};

/// Per-grain force magnitudes of a coupled run [N]: drag DgA V_p |u_f - v_p|, the
/// pressure force |-V_p grad p| and the rest (contacts, walls) |f - m g - pressure force|.
struct HydroDiagnostics {
  double drag_mean = 0, drag_max = 0;
  double pressure_mean = 0, pressure_max = 0;
  double contact_mean = 0, contact_max = 0;
};

/// Wall time spent in each phase [s] (kernels are fenced around the timers).
struct PhaseTimes {
  double neighbor = 0, contact = 0, integrate = 0;
  double communicate = 0;   // distributed runs: the ghosts' refresh between builds and the step's
                            // rebuild reduction (with the wait for the slowest process)
  double redistribute = 0;  // distributed runs: migration and ghost exchange at builds (in neighbor)
};

/// Kinematics of the rigid group of grains (group 2, see DemSystem::assign_groups), set by
/// whoever drives it (the shear cell's plate): the velocity its grains move with, and a plane
/// free grains cannot pass (polydisperse rigid grains leave holes a small grain would slip
/// through), normal to `axis` at `backing_at`, moving with the group.
struct GroupMotion {
  double velocity[3] = {0, 0, 0};  // [m/s]
  bool backing = false;
  int axis = 1;
  double backing_at = 0;  // [m]
};

template <class ExecSpace>
class DemSystem {
 public:
  using memory_space = typename ExecSpace::memory_space;

  DemSystem(const core::Scene& scene, const HostParticles& initial, ExecSpace space = ExecSpace());

  /// Advances one DEM step of scene.time.dt.
  void step();
  /// Evaluates forces at the current state (done once by the constructor);
  /// advance_springs = false re-evaluates the forces and leaves every spring as it is.
  void compute_forces(bool advance_springs = true);
  /// Removes every grain whose centre lies above `height` along `axis` (the
  /// preparation's trim); the springs of surviving pairs are kept. Returns the count removed.
  std::size_t remove_above(int axis, double height);
  /// Rebuilds the neighbour list now, optionally reordering grains by cell.
  void rebuild(bool reorder);

  Diagnostics diagnostics();
  HostParticles to_host();
  /// Grain groups (shear cells): grains with centre below `bottom` along `axis` are held fixed
  /// (group 1), those above `top` form a rigid group (group 2) that moves with
  /// group_motion().velocity. Returns the counts {fixed, rigid}, over every process.
  std::array<std::size_t, 2> assign_groups(int axis, double bottom, double top);
  GroupMotion& group_motion() { return motion_; }
  /// Called by step() after every force evaluation with the force the rest of the assembly
  /// puts on the rigid group (its grains and its backing plane, summed over every process)
  /// and the step: the driver (a servo) updates the motion the next step uses.
  using GroupDrive = std::function<void(const std::array<double, 3>& force, double dt, GroupMotion& motion)>;
  void set_group_drive(GroupDrive drive) { drive_ = std::move(drive); }
  /// Force on the rigid group's grains and backing plane from the last force evaluation [N],
  /// summed over every process (one reduction).
  std::array<double, 3> group_force();
  bool grouped() const { return grouped_; }
  /// Group of every grain (0 free, 1 fixed, 2 plate), rows as in particles(); empty if none.
  Kokkos::View<int*, memory_space> groups() const { return group_; }
  /// Largest grain speed [m/s] (one reduction).
  double max_speed();
  /// Shortest particle relaxation time m / drag [s] of a coupled run (infinity without drag).
  double min_relaxation_time();
  /// Brings velocities to the time of the positions (applies a deferred half kick).
  void synchronize();

  /// Restart: everything the next step needs beyond the scene (grains, time, contact springs
  /// with their partners' ids, wall springs, the coupling's per-grain fields) into `c`.
  void save_state(io::Checkpoint& c);
  /// On a system constructed from the checkpoint's grains (checkpoint_particles()) with the
  /// same scene (and enable_hydrodynamics() already called for a coupled run).
  void restore_state(const io::Checkpoint& c);
  static HostParticles checkpoint_particles(const io::Checkpoint& c);
  /// The grain-grain contacts of the last force evaluation with their tangential springs, by
  /// global id, each pair once (the smaller id first): what a packing file keeps.
  io::ContactTable contact_springs();
  /// Loads the springs of `table` into the pairs of the current list that it names (a
  /// collapse starting from a packing keeps the preparation's springs; wall springs start at
  /// zero). Pairs the list does not hold are skipped. Returns how many springs were loaded.
  std::size_t seed_contact_springs(const io::ContactTable& table);

  /// The coupling replaced the hydrodynamic force (`previous` holds the old one): the force
  /// the next kick uses changes by the difference; contacts are not re-evaluated (a
  /// re-evaluation would take their tangential springs one increment ahead).
  void hydro_force_changed(const Kokkos::View<double* [3], memory_space>& previous);

  double time() const { return time_; }
  double dt() const { return dt_; }
  std::int64_t steps() const { return steps_; }
  int rebuilds() const { return rebuilds_; }
  /// Entries of the neighbour list at its last build, over every process (one reduction).
  std::int64_t list_entries() const { return parallel::world().sum(static_cast<std::int64_t>(list_.entries)); }
  int reorders() const { return reorders_; }
  bool half_list() const { return list_.half; }
  /// Host half lists: whether the last force pass ran in slab phases (no per-thread
  /// force copies) rather than through a ScatterView.
  bool phased_contacts() const { return phased_contacts_; }
  /// Whether the last force evaluation took the host lanes (contact::ContactLanes).
  bool contact_lanes_used() const { return contact_lanes_used_; }
  /// The force passes' strategies. Each default is the fastest measured on the 10^5 bed
  /// (perf/bench_dem_step, docs/performance.md); the others evaluate the same law on the same
  /// pairs and serve that benchmark and the tests that check them against the defaults.
  struct PassStrategy {
    /// Host half lists: slab phases where the slabs allow (else a ScatterView); false: always
    /// the ScatterView.
    bool slab_phases = true;
    /// Host backends, Hertz-Mindlin without rolling resistance: a row's contacts eight at a
    /// time (lanes across rows); false: one at a time.
    bool lanes = true;
    /// The wall pass tests a grain only against the static walls near its list-build position
    /// and the moving walls; false: against every wall.
    bool cull_walls = true;
  };
  void set_strategy(const PassStrategy& strategy);
  const PassStrategy& strategy() const { return strategy_; }
  /// This process's grains (all of them in a run of one process).
  std::size_t size() const { return particles_.n; }
  /// Every process's grains (one reduction).
  std::size_t global_size() const;
  /// A run over several processes (parallel::world().size() > 1): each holds the grains of its
  /// box (rows [0, size())) and ghost copies of the grains within the ghost layer (a pair
  /// cutoff and a skin) of its faces (the rows after them), refreshed every step from their owners.
  bool distributed() const { return distributed_; }
  /// Distributed runs: max/mean grains per process at the last list build (1 in one process),
  /// how often the cut planes moved, and this process's ghost rows.
  double imbalance() const { return dist_.imbalance; }
  /// max/mean grains per process now (two reductions; 1 in one process).
  double current_imbalance() const {
    const auto& w = parallel::world();
    const double n = static_cast<double>(particles_.n), total = w.sum(n);
    return total > 0 ? w.max(n) * w.size() / total : 1.0;
  }
  int rebalances() const { return dist_.rebalances; }
  /// Grains that moved to another process at list builds, over every process (one reduction).
  std::int64_t migrated() const { return parallel::world().sum(dist_.migrated); }
  std::size_t ghosts() const { return distributed_ ? n_local_ - particles_.n : 0; }
  /// Distributed runs with parallel.boundary_pairs = "once": a pair across a process boundary
  /// is evaluated by the owner of its smaller-id grain, whose ghost row of the other grain
  /// collects the reaction; the reverse communication adds it to that grain's owner.
  bool boundary_pairs_once() const { return distributed_ && pairs_once_; }
  /// Reverse communication (boundary_pairs_once()): adds the ghost rows [size(), local_size())
  /// of s to the owned rows of the grains they copy, on their owners (one message to each
  /// adjacent process; the ghost rows are left as they were).
  void sum_ghost_rows(const Kokkos::View<double* [6], memory_space>& s);
  /// Bytes and messages this process sent to others (migration and ghosts at builds, the
  /// ghosts' refresh every step), since the start of the run.
  double bytes_sent() const { return dist_.bytes_sent; }
  std::int64_t messages_sent() const { return dist_.messages_sent; }
  /// Rows of the per-grain arrays and of the neighbour list: size() owned rows, then ghosts().
  std::size_t local_size() const { return particles_.n + ghosts(); }
  /// The decomposition: processes per axis and the cut planes along each axis [m].
  const parallel::RankGrid& rank_grid() const { return dist_.grid; }
  const std::array<std::vector<double>, 3>& cuts() const { return dist_.cuts; }
  const std::vector<std::string>& wall_names() const { return wall_names_; }
  /// Replaces the grain-grain friction and rolling resistance (a specimen's preparation aids);
  /// the stored springs stay, capped by the new friction at the next force evaluation.
  void set_grain_friction(double friction, double rolling_friction);
  /// Total volume of the grains [m^3] (one reduction).
  double solid_volume();
  /// Servo-controlled walls: wall k's position and velocity along its axis (the contact law
  /// sees the velocity; the position is the caller's to integrate). The wall goes to the
  /// device as a kernel argument (no copy from pageable host memory).
  void move_wall(int k, double position, double velocity);
  double wall_position(int k) const { return host_walls_[std::size_t(k)].position; }
  int wall_axis(int k) const { return host_walls_[std::size_t(k)].axis; }
  /// Force on every wall from the last force evaluation [N] (one small copy to the host; a
  /// reduction of the wall pass, summed in the same order on every run).
  std::vector<std::array<double, 3>> wall_forces();
  const PhaseTimes& phase_times() const { return times_; }
  /// Device memory of the DEM state, neighbour list and histories, per grain.
  double bytes_per_particle() const;

  /// Hydrodynamic forces from the fluid (CFD-DEM), frozen over the DEM substeps of a fluid
  /// step: an explicit force (pressure gradient and buoyancy) added to every grain's force,
  /// and a drag toward `fluid_velocity` with coefficient `drag` = DgA V_p [kg/s], integrated
  /// semi-implicitly in the velocity update (stable for any particle relaxation time).
  /// Allocated by enable_hydrodynamics(); a dry scene has none and pays nothing.
  struct Hydrodynamics {
    Kokkos::View<double* [3], memory_space> force, fluid_velocity;
    Kokkos::View<double*, memory_space> drag;
    /// Impulse each grain has received from the fluid since the coupling last cleared it:
    /// drag plus the dynamic-pressure force (buoyancy, -rho_f V_p g, excluded) [kg m/s].
    Kokkos::View<double* [3], memory_space> impulse;
    Kokkos::View<double*, memory_space> fluid_fraction;  // eps interpolated to the grain
  };
  /// explicit_drag: the drag enters the force like any other (unstable once the step exceeds
  /// about twice the particle relaxation time m/beta_p); default semi-implicit.
  /// fluid_density: the buoyancy rho_f V_p g is taken out of the impulse bookkeeping.
  void enable_hydrodynamics(bool explicit_drag = false, double fluid_density = 0);
  HydroDiagnostics hydro_diagnostics();
  /// Per-grain drag force vectors on the host (n*3), in the order of to_host().
  std::vector<double> drag_forces_host();
  bool hydrodynamics_enabled() const { return hydro_enabled_; }
  Hydrodynamics& hydrodynamics() { return hydro_; }

  ParticleSet<memory_space>& particles() {
    synchronize();
    return particles_;
  }
  NeighborList<ExecSpace>& neighbor_list() { return list_; }
  /// The grains' rows with positions and radii as they are; velocities may lag half a kick
  /// behind (see synchronize()), so read x, radius and id only.
  const ParticleSet<memory_space>& geometry() const { return particles_; }
  const Box& box() const { return box_; }
  ExecSpace execution_space() const { return space_; }
  /// What re-evaluating the last contacts needs beyond the grains and the list (the
  /// coarse-graining's grain stress): walls, their springs and touch flags, the grain law.
  struct ForceModel {
    Kokkos::View<contact::Wall*, memory_space> walls;
    Kokkos::View<float** [3], memory_space> wall_history;
    Kokkos::View<int*, memory_space> wall_mask;
    contact::PairLaw grain_law;
    Box box;
    double time = 0, dt = 0;
  };
  ForceModel force_model() const { return {walls_, wall_history_, wall_mask_, grain_law_, box_, time_, dt_}; }
  Kokkos::View<float** [3], memory_space> wall_history() const { return wall_history_; }

 private:
  // Distributed runs (distribution.cpp).
  /// Every per-grain array of the engine (what re-rowing and migration carry), one call each.
  template <class F>
  void for_each_grain_array(F&& f) {
    f(particles_.x);
    f(particles_.v);
    f(particles_.w);
    f(particles_.f);
    f(particles_.t);
    f(particles_.radius);
    f(particles_.id);
    f(wall_mask_);
    f(wall_history_);
    f(wall_rolling_);
    if (grouped_) f(group_);
    if (hydro_enabled_) {
      f(hydro_.force);
      f(hydro_.fluid_velocity);
      f(hydro_.drag);
      f(hydro_.impulse);
      f(hydro_.fluid_fraction);
    }
  }
  /// At every list build: the cut planes (moved when the imbalance asks), the grains to their
  /// owners with their springs, the ghosts from the processes around, the list over both.
  /// The first (the constructor's) starts from each process's share of the rows.
  void redistribute();
  /// Between builds, after each drift: the ghosts' positions and velocities from their owners.
  void refresh_ghosts();
  /// After the contact pass (boundary_pairs_once()): the ghosts' forces and torques to their owners.
  void sum_ghost_forces();
  /// The reverse communication of rank-2 Views (their ghost rows added to the owners' rows).
  template <class... Views>
  void reverse_sum(const Views&... v);
  void update_cuts();
  /// A checkpoint any process count restarts from (checkpoint.cpp): a distributed run's.
  void save_portable(io::Checkpoint& c);
  void restore_portable(const io::Checkpoint& c);
  /// The checkpoint keys both formats share: time, step and build counts, wall positions.
  void save_clock_and_walls(io::Checkpoint& c) const;
  void restore_clock_and_walls(const io::Checkpoint& c);
  struct Distribution {
    parallel::RankGrid grid;
    std::array<std::vector<double>, 3> cuts;  // dims[a] + 1 planes per axis
    double width = 0;                          // ghost layer: a pair's cutoff and a skin of travel
    Kokkos::View<int*, memory_space> send_rows;        // owned rows sent as ghosts, by destination
    Kokkos::View<double* [3], memory_space> send_shift;  // periodic image shift of each
    std::vector<int> send_count, recv_count;           // entries per destination / per source
    std::vector<int> adjacent;                         // processes whose boxes touch this one's
    Kokkos::View<int*, memory_space> near;             // near(p) = 1 for the adjacent processes
    Kokkos::View<double*, memory_space> forward_out, forward_in;  // the ghosts' refresh buffers
    Kokkos::View<int*, memory_space> ghost_rows;                   // size() .. local_size() - 1
    // The reverse communication: each owned row's send entries (offsets, entries), buffers.
    Kokkos::View<int*, memory_space> reverse_offsets, reverse_entries;
    Kokkos::View<double*, memory_space> reverse_out, reverse_in;
    double reverse_s = 0;  // time in the reverse communication (inside the contact pass)
    double bytes_sent = 0;                             // to other processes, builds and refreshes
    std::int64_t messages_sent = 0;
    double imbalance = 1;
    int rebalances = 0;
    std::int64_t migrated = 0;  // this process's grains received from others
    bool built = false;  // the first build (from each process's share of the rows) is done
  };
  Distribution dist_;
  bool distributed_ = false;
  bool pairs_once_ = false;  // parallel.boundary_pairs = "once"
  std::size_t n_local_ = 0;
  Box local_box_;  // distributed: this process's box grown by the ghost layer (binning, pairs)

  // The step's phases; their kernels are functors (integrator.hpp, list_marks.hpp): CUDA
  // device lambdas may not live in private members.
  void kick(double fraction);
  /// Kick and drift. Returns the largest squared displacement since the last build.
  double kick_drift();
  void remember_build_positions();
  void mark_near_walls();
  auto make_kick() const;  // the per-grain kick functor of kick() and kick_drift()
  auto make_walls(double time, bool advance_springs);  // the walls-and-body-forces functor
  void reorder_by_cell(Kokkos::View<int*, memory_space>& old_of_new, const Box& box);
  /// Re-rows every per-grain array: row k takes the old row old_of_new(k) (a
  /// permutation, or a selection with fewer rows).
  void apply_row_map(const Kokkos::View<int*, memory_space>& old_of_new);

  ExecSpace space_;
  core::Scene scene_;
  Box box_;
  ParticleSet<memory_space> particles_;
  NeighborList<ExecSpace> list_;
  Kokkos::View<float* [3], memory_space> x_at_build_;
  Kokkos::View<contact::Wall*, memory_space> walls_;
  std::vector<contact::Wall> host_walls_;
  std::vector<std::string> wall_names_;
  Kokkos::View<float** [3], memory_space> wall_history_;
  Kokkos::View<float** [3], memory_space> wall_rolling_;  // rolling springs (n x walls, or n x 0)
  bool rolling_springs_ = false;                           // contact.rolling_model = "spring"
  Kokkos::View<int*, memory_space> wall_mask_;  // bit k: touching wall k last step
  // Bit k: the grain's build position lies within r + skin of wall k (static walls only; see
  // mark_near_walls). The wall pass tests only these walls and the moving ones.
  Kokkos::View<int*, memory_space> wall_near_;
  // Bit k: every grain tests wall k. Moving walls (a gate opening by moving, a servo wall),
  // and with periodic axes the plates and planes across a periodic axis (a grain wrapped to
  // the other side of the box jumps further than its build position says).
  int always_walls_ = 0;
  PassStrategy strategy_;
  bool contact_lanes_used_ = false;
  bool hydro_enabled_ = false, hydro_explicit_ = false;
  double fluid_density_ = 0;
  Hydrodynamics hydro_;
  // The wall pass's reduction: 3 force components per wall (the force on the wall), then
  // the 3 of a servo plate's backing plane.
  Kokkos::View<double*, memory_space> wall_sums_;
  Kokkos::View<int*, memory_space> group_;  // empty unless assign_groups() was called
  bool grouped_ = false;
  GroupMotion motion_;
  GroupDrive drive_;  // empty: the rigid group moves at motion_.velocity as set
  ContactScatter<ExecSpace> scatter_;  // the half list's ScatterView fallback
  bool phased_contacts_ = false;  // last force pass: host half list in two slab phases (no copies)
  static constexpr bool host_memory_ = Kokkos::SpaceAccessibility<Kokkos::HostSpace, memory_space>::accessible;
  /// The host half list sums partner forces in slab phases, which need cell order at every build.
  bool wants_slab_phases() const {
    return Kokkos::SpaceAccessibility<ExecSpace, Kokkos::HostSpace>::accessible && list_.half && strategy_.slab_phases;
  }
  int layout_generation_ = 1;   // bumped when reordering or removal replaces the arrays
  contact::PairLaw grain_law_;
  bool aids_on_ = false;  // contact.aid_* in force until contact.aids_until
  double max_radius_ = 0;
  double gravity_[3] = {0, 0, 0};
  double dt_ = 0;
  double time_ = 0;
  std::int64_t steps_ = 0;
  int rebuilds_ = 0;
  int reorders_ = 0;
  bool euler_ = false;
  bool velocities_lag_ = false;  // velocities half a kick behind the positions
  PhaseTimes times_;
};

}  // namespace shoal::dem
