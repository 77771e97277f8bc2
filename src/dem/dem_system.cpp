#include "dem/dem_system.hpp"

#include <Kokkos_Timer.hpp>
#include <algorithm>
#include <limits>
#include <stdexcept>
#include <cmath>

#include "dem/pair_laws.hpp"
#include "io/checkpoint_views.hpp"
#include "kernels/kokkos_compat.hpp"
#include "dem/contacts/contact_pass.hpp"
#include "dem/integrator.hpp"
#include "dem/list_marks.hpp"
#include "dem/row_map.hpp"
#include "dem/wall_pass.hpp"
#include "parallel/communicator.hpp"

namespace shoal::dem {

namespace {
double elapsed_and_reset(Kokkos::Timer& t) {
  const double s = t.seconds();
  t.reset();
  return s;
}
}  // namespace

template <class ExecSpace>
DemSystem<ExecSpace>::DemSystem(const core::Scene& scene, const HostParticles& initial,
                                ExecSpace space)
    : space_(space), scene_(scene) {
  for (int a = 0; a < 3; ++a) {
    const auto ua = static_cast<std::size_t>(a);
    box_.set(a, scene.lo[ua], scene.hi[ua] - scene.lo[ua], scene.periodic[ua]);
    gravity_[a] = scene.gravity[ua];
  }
  dt_ = scene.time.dt;
  euler_ = scene.time.integrator == "euler";
  const auto& mat = scene.particles.material;
  grain_law_ = make_pair_law(scene.contact, mat, mat.youngs_modulus, mat.poisson_ratio,
                             scene.contact.restitution, scene.contact.friction);
  aids_on_ = scene.contact.aids_until > 0;
  if (aids_on_) set_grain_friction(scene.contact.aid_friction, scene.contact.aid_rolling_friction);

  // Walls
  for (const auto& w : scene.walls) {
    contact::Wall cw;
    cw.kind = w.kind == "plate" ? 1 : 0;
    cw.axis = w.axis;
    cw.side = w.side;
    cw.position = w.position;
    for (std::size_t a = 0; a < 3; ++a) {
      cw.lo[a] = w.lo[a];
      cw.hi[a] = w.hi[a];
      cw.open_velocity[a] = w.open_velocity[a];
    }
    cw.open_time = std::isfinite(w.open_time) ? w.open_time : 1e300;
    cw.open_mode = w.open_mode == "move" ? 1 : 0;
    const bool wraps = box_.any_periodic && (cw.kind == 1 || box_.periodic[cw.axis]);
    if ((cw.open_mode == 1 || wraps) && host_walls_.size() < 31) always_walls_ |= 1 << static_cast<int>(host_walls_.size());
    cw.law = make_pair_law(scene.contact, mat, w.youngs_modulus, w.poisson_ratio, w.restitution,
                           w.friction);
    host_walls_.push_back(cw);
    wall_names_.push_back(w.name);
  }
  walls_ = Kokkos::View<contact::Wall*, memory_space>("shoal::dem::walls", host_walls_.size());
  {
    auto h = Kokkos::create_mirror_view(walls_);
    for (std::size_t k = 0; k < host_walls_.size(); ++k) h(k) = host_walls_[k];
    Kokkos::deep_copy(space_, walls_, h);
  }
  wall_sums_ = Kokkos::View<double*, memory_space>("shoal::dem::wall_force", 3 * host_walls_.size() + 3);

  // Particles. Over several processes each takes a contiguous share of the rows; the first
  // list build sends every grain to the owner of its box.
  const auto& comm = parallel::world();
  const std::size_t all = initial.size(), procs = std::size_t(comm.size()), me = std::size_t(comm.rank());
  const std::size_t first = all * me / procs, n = all * (me + 1) / procs - first;
  for (std::size_t i = 0; i < all; ++i) max_radius_ = std::max(max_radius_, initial.radius[i]);
  particles_.allocate(n, mat.density);
  {
    auto hx = Kokkos::create_mirror_view(particles_.x);
    auto hv = Kokkos::create_mirror_view(particles_.v);
    auto hw = Kokkos::create_mirror_view(particles_.w);
    auto hr = Kokkos::create_mirror_view(particles_.radius);
    auto hid = Kokkos::create_mirror_view(particles_.id);
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = first + k;
      for (int c = 0; c < 3; ++c) {
        hx(k, c) = initial.position[3 * i + static_cast<std::size_t>(c)];
        const bool moves = !scene.particles.fixed;  // a fixed bed is at rest
        hv(k, c) = moves ? initial.velocity[3 * i + static_cast<std::size_t>(c)] : 0.0;
        hw(k, c) = moves ? initial.angular_velocity[3 * i + static_cast<std::size_t>(c)] : 0.0;
      }
      hr(k) = initial.radius[i];
      hid(k) = initial.id[i];
    }
    Kokkos::deep_copy(space_, particles_.x, hx);
    Kokkos::deep_copy(space_, particles_.v, hv);
    Kokkos::deep_copy(space_, particles_.w, hw);
    Kokkos::deep_copy(space_, particles_.radius, hr);
    Kokkos::deep_copy(space_, particles_.id, hid);
  }
  if (max_radius_ <= 0) max_radius_ = 0.5 * std::max(scene.particles.max_diameter(), 1e-12);
  x_at_build_ = Kokkos::View<float* [3], memory_space>("shoal::dem::position_at_build", n);
  wall_history_ = Kokkos::View<float** [3], memory_space>("shoal::dem::wall_history", n,
                                                           host_walls_.size());
  rolling_springs_ = scene.contact.rolling_model == "spring";
  wall_rolling_ = Kokkos::View<float** [3], memory_space>("shoal::dem::wall_rolling_history", n,
                                                          rolling_springs_ ? host_walls_.size() : 0);
  list_.rolling = rolling_springs_;
  wall_mask_ = Kokkos::View<int*, memory_space>("shoal::dem::wall_mask", n);
  if (host_walls_.size() > 31)
    throw std::runtime_error("shoal::dem: at most 31 walls are supported, the scene has " +
                             std::to_string(host_walls_.size()));

  const std::string& choice = scene.neighbors.force_list;
  list_.half = choice == "half" || (choice == "auto" && host_memory_);
  list_.skin = scene.neighbors.skin;
  distributed_ = parallel::world().size() > 1;
  if (distributed_) {
    // Each process holds a share of the rows here; the first build sends each grain to its owner.
    dist_.grid = parallel::choose_grid(scene, parallel::world().size());
    dist_.width = 2 * max_radius_ + 2 * list_.skin;  // a pair's cutoff, and a skin of travel
    pairs_once_ = scene.parallel.boundary_pairs == "once" && list_.half;  // a full list holds every pair in both rows
    strategy_.slab_phases = false;  // ghost rows follow the owned ones, not the cells' order
  }

  rebuild(scene.neighbors.sort_interval > 0);
  rebuilds_ = 0;
  reorders_ = 0;
  // The run's counters start with its first step: the constructor's build (a distributed run's
  // all-to-all from each process's share of the rows) is setup.
  times_ = PhaseTimes{};
  dist_.bytes_sent = 0;
  dist_.messages_sent = 0;
  compute_forces();
}

template <class ExecSpace>
void DemSystem<ExecSpace>::reorder_by_cell(Kokkos::View<int*, memory_space>& old_of_new, const Box& box) {
  list_.bin(space_, particles_, box, 2 * max_radius_ + list_.skin);
  const int n = static_cast<int>(particles_.n);
  old_of_new = Kokkos::View<int*, memory_space>("shoal::dem::old_of_new", n);
  Kokkos::deep_copy(space_, old_of_new, list_.cell_particles);
  apply_row_map(old_of_new);
  ++reorders_;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::apply_row_map(const Kokkos::View<int*, memory_space>& old_of_new) {
  auto& p = particles_;
  for_each_grain_array([&](auto& v) { permute_rows(space_, v, old_of_new); });
  if (old_of_new.extent(0) != p.n) {
    p.n = old_of_new.extent(0);
    x_at_build_ = Kokkos::View<float* [3], memory_space>("shoal::dem::position_at_build", p.n);
  }
  ++layout_generation_;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::remember_build_positions() {
  // Single precision suffices: the build position only enters a comparison with skin/2.
  Kokkos::parallel_for("shoal::dem::remember_build_position",
                       Kokkos::RangePolicy<ExecSpace>(space_, 0, static_cast<int>(local_size())),
                       BuildPositions<decltype(x_at_build_), decltype(particles_.x)>{x_at_build_, particles_.x});
  mark_near_walls();
}

template <class ExecSpace>
void DemSystem<ExecSpace>::mark_near_walls() {
  // Between two list builds no grain moves more than skin/2 from its build position (the
  // rebuild rule in step()), so a static wall further than r + skin from it cannot be touched
  // before the next build: the wall pass skips it. From the build positions (not the current
  // ones), so a run restarted from a checkpoint marks the same walls.
  const int n = static_cast<int>(local_size());
  if (static_cast<int>(wall_near_.extent(0)) != n)
    wall_near_ = Kokkos::View<int*, memory_space>("shoal::dem::wall_near", n);
  if (walls_.extent(0) == 0) return;
  NearWalls<decltype(wall_near_), decltype(x_at_build_), decltype(particles_.radius), decltype(walls_)> mark{
      wall_near_, x_at_build_, particles_.radius, walls_, static_cast<int>(walls_.extent(0)), list_.skin, time_};
  Kokkos::parallel_for("shoal::dem::mark_near_walls", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), mark);
}

template <class ExecSpace>
std::size_t DemSystem<ExecSpace>::remove_above(int axis, double height) {
  synchronize();
  const int n = static_cast<int>(particles_.n);
  Kokkos::View<int*, memory_space> kept_rows("shoal::dem::kept_rows", n);
  auto x = particles_.x;
  int kept = 0;
  Kokkos::parallel_scan(
      "shoal::dem::select_kept", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, int& count, bool final) {
        if (x(i, axis) <= height) {
          if (final) kept_rows(count) = i;
          ++count;
        }
      },
      kept);
  // The count removed is every process's (the preparation's decision); the rows are local.
  const auto removed = parallel::world().sum(static_cast<std::int64_t>(n - kept));
  if (kept == n) return static_cast<std::size_t>(removed);
  Kokkos::View<int*, memory_space> old_of_new("shoal::dem::old_of_new", kept);
  Kokkos::deep_copy(space_, old_of_new, Kokkos::subview(kept_rows, std::make_pair(0, kept)));
  apply_row_map(old_of_new);
  // The new list finds the springs of every surviving pair through old_of_new.
  list_.build(space_, particles_, box_, max_radius_, old_of_new);
  remember_build_positions();
  compute_forces(false);  // the removed grains no longer push: forces for the next kick
  return static_cast<std::size_t>(removed);
}

template <class ExecSpace>
void DemSystem<ExecSpace>::rebuild(bool reorder) {
  if (distributed_) {
    redistribute();
    remember_build_positions();
    ++rebuilds_;
    return;
  }
  wrap_positions(space_, particles_.x, static_cast<int>(particles_.n), box_);
  Kokkos::View<int*, memory_space> old_of_new;
  if (reorder || wants_slab_phases()) reorder_by_cell(old_of_new, box_);
  list_.build(space_, particles_, box_, max_radius_, old_of_new);
  remember_build_positions();
  ++rebuilds_;
}

template <class ExecSpace>
auto DemSystem<ExecSpace>::make_walls(double time, bool advance_springs) {
  GrainWalls<ParticleSet<memory_space>, Hydrodynamics, decltype(walls_), decltype(wall_history_), decltype(wall_mask_),
             decltype(group_)>
      w{3, particles_, hydro_, walls_, wall_history_, wall_mask_, group_, grain_law_, box_};
  w.nw = static_cast<int>(walls_.extent(0));
  w.value_count = static_cast<unsigned>(wall_sums_.extent(0));
  w.g0 = gravity_[0];
  w.g1 = gravity_[1];
  w.g2 = gravity_[2];
  w.dt = dt_;
  w.time = time;
  w.update = advance_springs;  // false: re-evaluate, leave every spring as it is
  w.hydro = hydro_enabled_;
  w.explicit_drag = hydro_enabled_ && hydro_explicit_;
  w.backing = grouped_ && motion_.backing;
  w.backing_axis = motion_.axis;
  w.backing_at = motion_.backing_at;
  w.plate_v = Vec3{motion_.velocity[0], motion_.velocity[1], motion_.velocity[2]};
  w.wall_roll = wall_rolling_;
  w.rolling = rolling_springs_;
  w.wall_near = wall_near_;
  w.always = strategy_.cull_walls ? always_walls_ : ~0;
  return w;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::compute_forces(bool advance_springs) {
  if (aids_on_ && time_ >= scene_.contact.aids_until) {
    // The aids come off: every force evaluated at t >= aids_until is the scene's own law.
    // Decided here, by the time of the evaluation alone, so a run restarted from a
    // checkpoint evaluates the same law at every step as the run that never stopped.
    set_grain_friction(scene_.contact.friction, scene_.contact.rolling_friction);
    aids_on_ = false;
  }
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  if (distributed_) {
    // The ghosts' forces start at zero: they collect the reactions of the pairs held in owned
    // rows, which the reverse communication sends to their owners (boundary_pairs = "once") or
    // nobody uses (each process evaluates its boundary pairs itself). The contact pass runs over
    // the ghost rows where the list holds pairs there (half list, both processes evaluate).
    if (list_.half && !pairs_once_) p.n = n_local_;
    auto f = p.f;
    auto t = p.t;
    Kokkos::parallel_for(
        "shoal::dem::ghost_forces", Kokkos::RangePolicy<ExecSpace>(space_, n, static_cast<int>(local_size())), KOKKOS_LAMBDA(int i) {
          for (int c = 0; c < 3; ++c) f(i, c) = t(i, c) = 0.0;
        });
  }
  // Walls and body forces start f and t; the wall forces are the pass's reduction, left on
  // the device (read at log times and by servo walls).
  Kokkos::parallel_reduce("shoal::dem::walls_and_gravity", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
                          make_walls(time_, advance_springs), wall_sums_);
  const double dt = dt_;

  const ContactSweep<memory_space> sweep{p,          list_.offsets, list_.neighbors,       list_.history, grain_law_,
                                         distributed_ ? local_box_ : box_,       dt,            advance_springs,       list_.rolling_history,
                                         list_.rolling};
  ContactPassChoice choice;
  choice.slab_phases = strategy_.slab_phases;
  choice.lanes = strategy_.lanes;
  choice.one_thread_direct = distributed_;
  const ContactPassTaken taken = contact_pass(space_, p, list_, sweep, choice, scatter_, layout_generation_);
  phased_contacts_ = taken.phased;
  contact_lanes_used_ = taken.lanes;
  if (pairs_once_) {
    shoal::fence(space_, "shoal::dem::contacts");
    Kokkos::Timer reverse;
    sum_ghost_forces();
    dist_.reverse_s += reverse.seconds();
  }
}

template <class ExecSpace>
auto DemSystem<ExecSpace>::make_kick() const {
  GrainKick<ParticleSet<memory_space>, Hydrodynamics, Kokkos::View<int*, memory_space>> k{particles_, hydro_,
                                                                                        group_};
  k.grouped = grouped_;
  for (int c = 0; c < 3; ++c) k.plate_v[c] = motion_.velocity[c];
  k.semi_implicit = hydro_enabled_ && !hydro_explicit_;
  k.book = hydro_enabled_;
  k.buoyancy = fluid_density_ * 4.0 / 3.0 * shoal::pi;
  for (int c = 0; c < 3; ++c) k.g[c] = gravity_[c];
  return k;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::kick(double fraction) {
  const int n = static_cast<int>(particles_.n);
  const double h = fraction * dt_;
  using Kick = decltype(make_kick());
  Kokkos::parallel_for("shoal::dem::kick", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KickAll<Kick>{make_kick(), h});
}

template <class ExecSpace>
double DemSystem<ExecSpace>::kick_drift() {
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  auto x0 = x_at_build_;
  // Velocity Verlet's closing half kick of the previous step is deferred into
  // this one (one pass over the grains less); synchronize() applies it on demand.
  // Deferred or not, it is the same half kick in the same order (not one kick of dt, which
  // rounds differently and, with the semi-implicit drag, is another scheme). The compiler may
  // still contract its multiply-adds differently here and in synchronize()'s KickAll: only a
  // build without contraction (SHOAL_STRICT_FP) gives the same bits whether or not something
  // observed the velocities before a step (a log row, a frame, a checkpoint), and so restarts
  // that go on exactly as the uninterrupted run for every scene.
  const double h = (euler_ ? 1.0 : 0.5) * dt_;
  const bool closing_half = !euler_ && velocities_lag_;
  velocities_lag_ = false;
  using Kick = decltype(make_kick());
  double max_disp2 = 0;
  Kokkos::parallel_reduce("shoal::dem::kick_drift", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
                          KickDrift<Kick, ParticleSet<memory_space>, decltype(x_at_build_)>{
                              make_kick(), p, x0, h, dt_, closing_half ? 2 : 1},
                          Kokkos::Max<double>(max_disp2));
  return max_disp2;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::step() {
  if (scene_.particles.fixed) {  // a fixed bed: time passes, nothing moves
    time_ += dt_;
    ++steps_;
    return;
  }
  Kokkos::Timer timer;
  // The rebuild decision is every process's: the largest displacement anywhere.
  const double local_disp2 = kick_drift();
  times_.integrate += elapsed_and_reset(timer);
  const double max_disp2 = parallel::world().max(local_disp2);
  times_.communicate += elapsed_and_reset(timer);  // with the wait for the slowest process
  time_ += dt_;
  const double half_skin = 0.5 * list_.skin;
  if (max_disp2 > half_skin * half_skin) {
    const auto interval = scene_.neighbors.sort_interval;
    rebuild(interval > 0 && rebuilds_ % interval == 0);
    shoal::fence(space_, "shoal::dem::rebuild");
    times_.neighbor += elapsed_and_reset(timer);
  } else if (distributed_) {
    refresh_ghosts();
    times_.communicate += elapsed_and_reset(timer);
  }
  const double reverse_before = dist_.reverse_s;
  compute_forces(true);
  shoal::fence(space_, "shoal::dem::forces");
  // The reverse communication inside the force evaluation counts as communication.
  const double reverse = dist_.reverse_s - reverse_before;
  times_.contact += elapsed_and_reset(timer) - reverse;
  times_.communicate += reverse;
  if (grouped_ && drive_) drive_(group_force(), dt_, motion_);
  if (!euler_) velocities_lag_ = true;  // closing half kick deferred (see kick_drift)
  ++steps_;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::synchronize() {
  if (!velocities_lag_) return;
  kick(0.5);
  velocities_lag_ = false;
}

template <class ExecSpace>
HostParticles DemSystem<ExecSpace>::to_host() {
  synchronize();
  HostParticles h;
  const std::size_t n = particles_.n;
  h.resize(n);
  auto hx = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.x);
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.v);
  auto hw = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.w);
  auto hr = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.radius);
  auto hid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t c = 0; c < 3; ++c) {
      h.position[3 * i + c] = hx(i, c);
      h.velocity[3 * i + c] = hv(i, c);
      h.angular_velocity[3 * i + c] = hw(i, c);
    }
    h.radius[i] = hr(i);
    h.id[i] = hid(i);
  }
  if (distributed_) {
    // Every process's grains on the first, in rank order (output is written there).
    const auto& comm = parallel::world();
    HostParticles all;
    all.position = comm.gather(h.position);
    all.velocity = comm.gather(h.velocity);
    all.angular_velocity = comm.gather(h.angular_velocity);
    all.radius = comm.gather(h.radius);
    all.id = comm.gather(h.id);
    return all;
  }
  return h;
}

template <class ExecSpace>
double DemSystem<ExecSpace>::bytes_per_particle() const {
  // Per owned grain, the ghost rows' arrays included (a distributed run's arrays hold both).
  const double n = static_cast<double>(std::max<std::size_t>(particles_.n, 1));
  double bytes = static_cast<double>(ParticleSet<memory_space>::bytes_per_particle()) * double(local_size());
  bytes += static_cast<double>(x_at_build_.span() * sizeof(float));
  bytes += static_cast<double>((wall_history_.span() + wall_rolling_.span()) * sizeof(float) +
                               (wall_mask_.span() + wall_near_.span()) * sizeof(int));
  bytes += static_cast<double>(list_.bytes());
  if (hydro_enabled_) bytes += 7.0 * sizeof(double) * n;
  if (list_.half && !phased_contacts_) {
    // ScatterView copies of f and t, one per thread on CPUs (none with atomics on GPUs).
    if (host_memory_) bytes += 2.0 * 3 * sizeof(double) * n * ExecSpace().concurrency();
  }
  return bytes / n;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::set_grain_friction(double friction, double rolling_friction) {
  core::ContactSpec spec = scene_.contact;
  spec.rolling_friction = rolling_friction;
  const auto& mat = scene_.particles.material;
  grain_law_ = make_pair_law(spec, mat, mat.youngs_modulus, mat.poisson_ratio, spec.restitution, friction);
}

template <class ExecSpace>
void DemSystem<ExecSpace>::move_wall(int k, double position, double velocity) {
  auto& w = host_walls_.at(std::size_t(k));
  // Once moved, always tested by every grain (its near marks were made where it stood).
  if (position != w.position || velocity != 0) always_walls_ |= 1 << k;
  w.position = position;
  for (double& d : w.drift) d = 0;
  w.drift[w.axis] = velocity;
  // The wall travels as a kernel argument: no staging through pageable host memory (a
  // servo wall moves every step).
  auto walls = walls_;
  const contact::Wall moved = w;
  Kokkos::parallel_for(
      "shoal::dem::move_wall", Kokkos::RangePolicy<ExecSpace>(space_, 0, 1), KOKKOS_LAMBDA(int) { walls(k) = moved; });
}

template <class ExecSpace>
void DemSystem<ExecSpace>::set_strategy(const PassStrategy& strategy) {
  // Takes effect at the next force evaluation (slab phases: at the next list build, which
  // puts the rows in cell order).
  strategy_ = strategy;
}

template <class ExecSpace>
std::vector<std::array<double, 3>> DemSystem<ExecSpace>::wall_forces() {
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), wall_sums_);
  std::vector<double> hf(h.data(), h.data() + h.extent(0));  // a copy: h may alias wall_sums_
  parallel::world().sum(hf.data(), static_cast<int>(hf.size()));
  std::vector<std::array<double, 3>> out(host_walls_.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = {hf[3 * k], hf[3 * k + 1], hf[3 * k + 2]};
  return out;
}

#define SHOAL_INSTANTIATE_DEM(SPACE) template class DemSystem<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM)

}  // namespace shoal::dem
