#include "dem/dem_system.hpp"

#include <Kokkos_Timer.hpp>
#include <algorithm>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <unordered_map>
#include <cmath>

#include "dem/pair_laws.hpp"
#include "io/checkpoint_views.hpp"
#include "kernels/contact/contact_lanes.hpp"
#include "kernels/kokkos_compat.hpp"

namespace shoal::dem {

namespace {

/// Force of the pair (i, j) on i and the torques on both, for a pair known to
/// overlap: d = x_j - x_i (minimum image), dist2 = |d|^2 < (r_i + r_j)^2.
struct PairResult {
  Vec3 force_i, torque_i, torque_j;
  Vec3 normal;       // unit vector from i to j
  double delta = 0;  // overlap
};

/// Moment of inertia of a solid sphere, as ParticleSet::inertia; read by the contact law only
/// under a rolling spin limit or a rolling spring.
KOKKOS_INLINE_FUNCTION double sphere_inertia(double m, double r) { return 0.4 * m * r * r; }

KOKKOS_INLINE_FUNCTION PairResult pair_force(const contact::PairLaw& law, const Vec3& d, double dist2,
                                             double ri, double rj, double mi, double mj, const Vec3& vi,
                                             const Vec3& vj, const Vec3& wi, const Vec3& wj, Vec3& spring,
                                             double dt, Vec3* rolling = nullptr) {
  const double dist = shoal::sqrt(dist2);
  const Vec3 n = (1.0 / dist) * d;
  const double delta = ri + rj - dist;
  // R* and m* with one division.
  const double r_sum = ri + rj, m_sum = mi + mj;
  const double inv = 1.0 / (r_sum * m_sum);
  const double r_eff = ri * rj * m_sum * inv;
  const double m_eff = mi * mj * r_sum * inv;
  const Vec3 v_rel = (vi - vj) + cross(ri * wi + rj * wj, n);
  double i_eff = 0;
  if (law.rolling_spin_limit > 0 || law.rolling_spring) {
    const double ii = sphere_inertia(mi, ri), ij = sphere_inertia(mj, rj);
    i_eff = ii * ij / (ii + ij);
  }
  const contact::ContactForce c =
      contact::evaluate_contact(law, delta, r_eff, m_eff, n, v_rel, wi - wj, spring, dt, i_eff, rolling);
  PairResult out;
  out.force_i = c.force;
  out.torque_i = cross(ri * n, c.tangential) + c.rolling_torque;
  out.torque_j = cross(rj * n, c.tangential) - c.rolling_torque;
  out.normal = n;
  out.delta = delta;
  return out;
}

/// The overlap of a grain with a wall (<= 0: apart; a removed gate is always apart).
KOKKOS_INLINE_FUNCTION double wall_overlap(const contact::Wall& wall, double time, const Vec3& xi, double r,
                                           Vec3& nrm) {
  return wall.active(time) ? wall.overlap(xi, r, time, nrm) : -1.0;
}

/// The contact force of a grain on a wall it overlaps by delta > 0 along nrm.
KOKKOS_INLINE_FUNCTION contact::ContactForce wall_force_on(const contact::Wall& wall, double time, double dt,
                                                          const Vec3& vi, const Vec3& wi, double r, double m,
                                                          const Vec3& nrm, double delta, Vec3& spring,
                                                          Vec3* rolling = nullptr) {
  const Vec3 v_rel = vi + cross(r * wi, nrm) - wall.velocity(time);
  const bool inertia = wall.law.rolling_spin_limit > 0 || wall.law.rolling_spring;
  return contact::evaluate_contact(wall.law, delta, r, m, nrm, v_rel, wi, spring, dt,
                                   inertia ? sphere_inertia(m, r) : 0.0, rolling);
}

/// A grain (centre xi, radius r, mass m) against one wall: false when apart; otherwise the
/// contact force `c` from the spring, the normal `nrm` (grain to wall) and the overlap.
KOKKOS_INLINE_FUNCTION bool wall_contact(const contact::Wall& wall, double time, double dt, const Vec3& xi,
                                         const Vec3& vi, const Vec3& wi, double r, double m, Vec3& spring,
                                         contact::ContactForce& c, Vec3& nrm, double& delta,
                                         Vec3* rolling = nullptr) {
  delta = wall_overlap(wall, time, xi, r, nrm);
  if (delta <= 0) return false;
  c = wall_force_on(wall, time, dt, vi, wi, r, m, nrm, delta, spring, rolling);
  return true;
}

template <class View>
KOKKOS_FORCEINLINE_FUNCTION Vec3 load(const View& v, int i) {
  return {v(i, 0), v(i, 1), v(i, 2)};
}

/// Springs are stored in single precision: they are small displacements whose
/// relative precision 1e-7 is far below the accuracy of the contact model.
template <class View>
KOKKOS_FORCEINLINE_FUNCTION void store(const View& v, int i, const Vec3& x) {
  v(i, 0) = static_cast<float>(x.x);
  v(i, 1) = static_cast<float>(x.y);
  v(i, 2) = static_cast<float>(x.z);
}

/// Where a contact pass adds its sums: force and torque rows f, t (the grains' views, or
/// references to a ScatterView's accesses, which do not copy). operator(): a row's own sum to its grain; react: a half-list
/// pair's reaction to the partner j.
template <class Forces, class Torques>
struct AddToGrain {
  Forces f;
  Torques t;
  KOKKOS_INLINE_FUNCTION void operator()(int i, const Vec3& fi, const Vec3& ti) const {
    f(i, 0) += fi.x; f(i, 1) += fi.y; f(i, 2) += fi.z;
    t(i, 0) += ti.x; t(i, 1) += ti.y; t(i, 2) += ti.z;
  }
  KOKKOS_INLINE_FUNCTION void react(int j, const PairResult& r) const {
    f(j, 0) -= r.force_i.x; f(j, 1) -= r.force_i.y; f(j, 2) -= r.force_i.z;
    t(j, 0) += r.torque_j.x; t(j, 1) += r.torque_j.y; t(j, 2) += r.torque_j.z;
  }
};

/// The contacts of grain i over its list row: sums the force and torque on i,
/// hands each contact to `partner(j, result)` (the half list adds the reaction
/// to j there), and keeps the touch flags and springs of the row.
template <class MemorySpace>
struct ContactSweep {
  ParticleSet<MemorySpace> p;
  Kokkos::View<int*, MemorySpace> offsets, nbr;
  Kokkos::View<float* [3], MemorySpace> hist;
  contact::PairLaw law;
  Box box;
  double dt;
  bool update_history;  // false: evaluate forces, leave flags and springs as they are
  Kokkos::View<float* [3], MemorySpace> roll{};  // rolling springs (rolling = true)
  bool rolling = false;
  // Host, Hertz-Mindlin without rolling resistance: touching pairs evaluated
  // contact::host_lanes at a time (contact::ContactLanes, SIMD); the same law as the scalar row.
  bool lanes = false;
  // Whether the partner receives reactions (half list): its force rows are prefetched then.
  bool reactions = true;

  /// One row with the scalar law (`lanes` does not apply here: see rows()).
  template <class Partner>
  KOKKOS_INLINE_FUNCTION void operator()(int i, Vec3& fi, Vec3& ti, Partner&& partner) const {
    // The rolling springs' test hoisted out of the row: without them the contact law's spring
    // branch folds away (measured 8% of the step when tested per contact).
    if (rolling) row<true>(i, fi, ti, partner);
    else row<false>(i, fi, ti, partner);
  }

  /// Whether the lanes apply to `law` on `ExecSpace`: host execution (not merely host-accessible
  /// memory, as with CUDA UVM) and Hertz-Mindlin without rolling
  /// resistance. With the rolling spring model and mu_r = 0 (a specimen's rolling aids came
  /// off) the spring carries no torque, so the lanes apply too; they leave the rolling springs
  /// of the list as they are (the scalar row would zero them), unused while mu_r = 0 (aids
  /// come off once, so mu_r does not rise again in a run).
  template <class ExecSpace>
  static bool lanes_apply(const contact::PairLaw& law) {
    return Kokkos::SpaceAccessibility<ExecSpace, Kokkos::HostSpace>::accessible &&
           law.model == contact::Model::hertz_mindlin && law.rolling_friction == 0;
  }

  /// Rows [begin, end): their reactions to `partner(j, result)`, each row's own sum to
  /// `commit(i, force, torque)`. With lanes, the lanes run on across the rows.
  template <class Partner, class Commit>
  KOKKOS_INLINE_FUNCTION void rows(int begin, int end, Partner& partner, Commit&& commit) const {
    if (lanes) {
      rows_lanes(begin, end, partner, commit);
      return;
    }
    for (int i = begin; i < end; ++i) {
      Vec3 fi{}, ti{};
      (*this)(i, fi, ti, partner);
      commit(i, fi, ti);
    }
  }

  /// Rows per work item of a contact pass: enough for the lanes to fill across rows (host),
  /// one otherwise.
  int rows_per_item() const { return lanes ? 64 : 1; }

  /// rows() for work item `item` of rows_per_item() rows among n.
  template <class Partner, class Commit>
  KOKKOS_INLINE_FUNCTION void rows_of_item(int item, int per_item, int n, Partner& partner, Commit&& commit) const {
    const int begin = item * per_item;
    rows(begin, begin + per_item < n ? begin + per_item : n, partner, commit);
  }

  /// row<false> for the rows [begin, end) with the touching pairs gathered into lanes and
  /// evaluated together: the same springs, flags, forces and order of sums. The gather has no
  /// data-dependent branch (every entry is written into the next free lane, which advances
  /// only when the pair touches): the apart-or-touching test of each entry, a coin toss in a
  /// dense packing, no longer mispredicts and holds back the loads of the entries after it.
  /// The lanes run on across rows: a lane set is evaluated when
  /// full, whichever rows its pairs came from (a dense packing has ~2.3 touching pairs per
  /// half-list row, so lanes filled row by row ran half empty). `commit(i, f, t)` receives
  /// row i's summed force and torque once its last pair is evaluated, before any pair of a
  /// later row reaches `partner`: within one work item every sum sees the additions in the
  /// order of the rows, as row by row. Rows without a touching pair are not committed (their
  /// sum is zero; only a force of exactly -0.0 would have become +0.0).
  template <class Partner, class Commit>
  KOKKOS_INLINE_FUNCTION void rows_lanes(int begin, int end, Partner& partner, Commit&& commit) const {
#if !defined(__CUDA_ARCH__) && !defined(__HIP_DEVICE_COMPILE__)
    constexpr int W = contact::host_lanes;
    contact::ContactLanes<W> c;
    int kk[W], jj[W], ii[W];
    int m = 0;
    int open = -1;  // the row whose sum is being gathered
    Vec3 fo{}, to{};
    auto flush = [&](int count) {
      for (int l = 0; l < W; ++l) {
        const int s = l < count ? l : 0;  // idle lanes repeat lane 0 (results unused)
        const int j = jj[s], i = ii[s];
        if (l >= count) {
          c.dx[l] = c.dx[0]; c.dy[l] = c.dy[0]; c.dz[l] = c.dz[0]; c.dist2[l] = c.dist2[0];
          c.rj[l] = c.rj[0]; c.sx[l] = c.sx[0]; c.sy[l] = c.sy[0]; c.sz[l] = c.sz[0];
          c.ri[l] = c.ri[0]; c.mi[l] = c.mi[0];
        }
        const Vec3 vi = load(p.v, i), wi = load(p.w, i), vj = load(p.v, j), wj = load(p.w, j);
        const Vec3 u = c.ri[l] * wi + c.rj[l] * wj;
        c.mj[l] = p.mass(j);
        c.vx[l] = vi.x - vj.x; c.vy[l] = vi.y - vj.y; c.vz[l] = vi.z - vj.z;
        c.ux[l] = u.x; c.uy[l] = u.y; c.uz[l] = u.z;
      }
      c.evaluate(law, dt);
      for (int l = 0; l < count; ++l) {
        if (ii[l] != open) {
          if (open >= 0) commit(open, fo, to);
          open = ii[l];
          fo = Vec3{};
          to = Vec3{};
        }
        PairResult r;
        r.force_i = {c.fx[l], c.fy[l], c.fz[l]};
        r.torque_i = {c.tix[l], c.tiy[l], c.tiz[l]};
        r.torque_j = {c.tjx[l], c.tjy[l], c.tjz[l]};
        r.normal = {c.nx[l], c.ny[l], c.nz[l]};
        r.delta = c.delta[l];
        fo += r.force_i;
        to += r.torque_i;
        partner(jj[l], r);
        if (update_history) store(hist, kk[l], Vec3{c.sx[l], c.sy[l], c.sz[l]});
      }
    };
    for (int i = begin; i < end; ++i) {
      const Vec3 xi = load(p.x, i);
      const double ri = p.radius(i), mi = p.mass(i);
      const int stop = offsets(i + 1);
      for (int k = offsets(i); k < stop; ++k) {
        const int code = nbr(k);
        const int j = neighbor_index(code);
        // The partner's rows the flush reads and writes, requested now (a pair waits in
        // its lane for up to W touching pairs): their loads missed the cache in profiles.
        __builtin_prefetch(&p.v(j, 0));
        __builtin_prefetch(&p.w(j, 0));
        if (reactions) {
          __builtin_prefetch(&p.f(j, 0), 1);
          __builtin_prefetch(&p.t(j, 0), 1);
        }
        const Vec3 d = box.separation(xi, load(p.x, j));
        const double dist2 = norm2(d);
        const double rj = p.radius(j);
        const double reach = ri + rj;
        const bool touching = (dist2 < reach * reach) & (dist2 > 0);
        const bool was = neighbor_touching(code);
        // Apart: only the geometry was read and the spring is dropped; touching: the spring
        // from the list (zero when the pair was apart before). An apart entry's lane is
        // overwritten by the next entry.
        if (update_history) nbr(k) = touching ? ~j : j;
        const float h0 = hist(k, 0), h1 = hist(k, 1), h2 = hist(k, 2);
        c.dx[m] = d.x; c.dy[m] = d.y; c.dz[m] = d.z; c.dist2[m] = dist2; c.rj[m] = rj;
        c.ri[m] = ri; c.mi[m] = mi;
        c.sx[m] = was ? double(h0) : 0.0;
        c.sy[m] = was ? double(h1) : 0.0;
        c.sz[m] = was ? double(h2) : 0.0;
        kk[m] = k;
        jj[m] = j;
        ii[m] = i;
        m += touching;
        if (m == W) {
          flush(W);
          m = 0;
        }
      }
    }
    if (m > 0) flush(m);
    if (open >= 0) commit(open, fo, to);
#else
    for (int i = begin; i < end; ++i) {
      Vec3 fi{}, ti{};
      row<false>(i, fi, ti, partner);
      commit(i, fi, ti);
    }
#endif
  }

  template <bool Rolling, class Partner>
  KOKKOS_INLINE_FUNCTION void row(int i, Vec3& fi, Vec3& ti, Partner& partner) const {
    const Vec3 xi = load(p.x, i), vi = load(p.v, i), wi = load(p.w, i);
    const double ri = p.radius(i), mi = p.mass(i);
    for (int k = offsets(i); k < offsets(i + 1); ++k) {
      const int code = nbr(k);
      const int j = neighbor_index(code);
      const Vec3 d = box.separation(xi, load(p.x, j));
      const double dist2 = norm2(d);
      const double reach = ri + p.radius(j);
      if (dist2 >= reach * reach || dist2 <= 0) {
        // Apart: only the geometry was read; the spring is dropped.
        if (update_history && neighbor_touching(code)) nbr(k) = j;
        continue;
      }
      Vec3 spring = neighbor_touching(code) ? load(hist, k) : Vec3{};
      Vec3 theta = Rolling && neighbor_touching(code) ? load(roll, k) : Vec3{};
      if (update_history && !neighbor_touching(code)) nbr(k) = ~j;
      const PairResult r = pair_force(law, d, dist2, ri, p.radius(j), mi, p.mass(j), vi, load(p.v, j), wi,
                                      load(p.w, j), spring, dt, Rolling ? &theta : nullptr);
      fi += r.force_i;
      ti += r.torque_i;
      partner(j, r);
      if (update_history) {
        store(hist, k, spring);
        if (Rolling) store(roll, k, theta);
      }
    }
  }
};

/// v(k, ...) <- v(perm(k), ...) for Views of rank 1 to 3, k < perm.extent(0) (a free function:
/// CUDA forbids device lambdas in generic lambdas and private members).
template <class ExecSpace, class View, class Perm>
void permute_rows(const ExecSpace& space, View& v, const Perm& perm) {
  const int n = static_cast<int>(perm.extent(0));  // fewer rows than v: a selection
  View out;
  if constexpr (View::rank_dynamic == 1) {
    out = View(v.label(), perm.extent(0));
  } else {
    static_assert(View::rank_dynamic == 2, "permute_rows: up to two run-time extents");
    out = View(v.label(), perm.extent(0), v.extent(1));
  }
  const int e1 = static_cast<int>(v.extent(1)), e2 = static_cast<int>(v.extent(2));
  auto src = v;
  Kokkos::parallel_for(
      "shoal::dem::reorder", Kokkos::RangePolicy<ExecSpace>(space, 0, n), KOKKOS_LAMBDA(int k) {
        // Everything is captured up here: CUDA lambdas may not first-capture inside `if constexpr`.
        const int from = perm(k);
        const auto& to_view = out;
        const auto& from_view = src;
        const int n1 = e1, n2 = e2;
        if constexpr (View::rank == 1) {
          to_view(k) = from_view(from);
        } else if constexpr (View::rank == 2) {
          for (int a = 0; a < n1; ++a) to_view(k, a) = from_view(from, a);
        } else {
          for (int a = 0; a < n1; ++a)
            for (int b = 0; b < n2; ++b) to_view(k, a, b) = from_view(from, a, b);
        }
      });
  v = out;
}

double elapsed_and_reset(Kokkos::Timer& t) {
  const double s = t.seconds();
  t.reset();
  return s;
}

/// Body forces (gravity, the coupling's explicit forces) and the walls of one grain: it
/// writes only its own force and torque, so this initialises f and t for the contact pass.
/// Run by compute_forces() or fused into the step's kick-drift pass (one pass over the grains
/// less), after the drift, with the same state either way.
template <class Particles, class Hydro, class Walls, class WallHistory, class Mask, class Forces,
          class Groups, class Backing>
struct GrainWalls {
  Particles p;
  Hydro hy;
  Walls walls;
  WallHistory wall_hist;
  Mask wall_mask;
  Forces wall_force;
  Groups group;
  Backing backing_force;
  contact::PairLaw backing_law;
  Box box;  // walls see the periodic image inside the box (as after a rebuild's wrap)
  int nw = 0;
  double g0 = 0, g1 = 0, g2 = 0, dt = 0, time = 0;
  bool update = true, hydro = false, explicit_drag = false;
  // A servo plate's backing plane (see Plate::backing): free grains only.
  bool backing = false;
  int backing_axis = 1;
  double backing_at = 0;
  Vec3 plate_v{};
  WallHistory wall_roll{};  // rolling springs (rolling = true)
  bool rolling = false;
  // Walls a grain can touch before the next list build: those near its build position and
  // those every grain tests (moving, or across a periodic axis); cull = false: every wall.
  Mask wall_near{};
  int always = 0;
  bool cull = false;

  KOKKOS_INLINE_FUNCTION void operator()(int i) const {
    if (rolling) grain<true>(i);
    else grain<false>(i);
  }

  template <bool Rolling>
  KOKKOS_INLINE_FUNCTION void grain(int i) const {
    const auto& hydro_force = hy.force;
    const auto& hydro_drag = hy.drag;
    const auto& hydro_uf = hy.fluid_velocity;
        const double m = p.mass(i), r = p.radius(i);
        Vec3 f{m * g0, m * g1, m * g2};
        if (hydro) f = f + Vec3{hydro_force(i, 0), hydro_force(i, 1), hydro_force(i, 2)};
        if (explicit_drag) {
          const double b = hydro_drag(i);
          f = f + Vec3{b * (hydro_uf(i, 0) - p.v(i, 0)), b * (hydro_uf(i, 1) - p.v(i, 1)), b * (hydro_uf(i, 2) - p.v(i, 2))};
        }
        Vec3 tq{};
        // Springs of walls not touched last step are stale and never read.
        const int touched = wall_mask(i);
        int touching = 0;
        const int candidates = cull ? (wall_near(i) | always) : ~0;
        const Vec3 xi{box.wrap(0, p.x(i, 0)), box.wrap(1, p.x(i, 1)), box.wrap(2, p.x(i, 2))};
        const Vec3 vi = candidates ? load(p.v, i) : Vec3{}, wi = candidates ? load(p.w, i) : Vec3{};
        for (int k = 0; candidates && k < nw; ++k) {
          if (!((candidates >> k) & 1)) continue;
          Vec3 nrm;
          const contact::Wall& wall = walls(k);
          const double delta = wall_overlap(wall, time, xi, r, nrm);
          if (delta <= 0) continue;  // most grains touch no wall: their springs are never loaded
          const bool was = (touched >> k) & 1;
          Vec3 spring = was ? Vec3{wall_hist(i, k, 0), wall_hist(i, k, 1), wall_hist(i, k, 2)} : Vec3{};
          Vec3 theta = Rolling && was ? Vec3{wall_roll(i, k, 0), wall_roll(i, k, 1), wall_roll(i, k, 2)} : Vec3{};
          const contact::ContactForce c =
              wall_force_on(wall, time, dt, vi, wi, r, m, nrm, delta, spring, Rolling ? &theta : nullptr);
          f += c.force;
          tq += cross(r * nrm, c.tangential) + c.rolling_torque;
          Kokkos::atomic_add(&wall_force(k, 0), -c.force.x);
          Kokkos::atomic_add(&wall_force(k, 1), -c.force.y);
          Kokkos::atomic_add(&wall_force(k, 2), -c.force.z);
          if (update) {
            wall_hist(i, k, 0) = static_cast<float>(spring.x);
            wall_hist(i, k, 1) = static_cast<float>(spring.y);
            wall_hist(i, k, 2) = static_cast<float>(spring.z);
            if (Rolling) {
              wall_roll(i, k, 0) = static_cast<float>(theta.x);
              wall_roll(i, k, 1) = static_cast<float>(theta.y);
              wall_roll(i, k, 2) = static_cast<float>(theta.z);
            }
          }
          touching |= 1 << k;
        }
        if (update && touching != touched) wall_mask(i) = touching;
        if (backing && group(i) == 0 && xi[backing_axis] + r > backing_at) {
          // Frictionless in effect: the tangential spring starts from zero every step.
          Vec3 nrm{}, spring{};
          (backing_axis == 0 ? nrm.x : (backing_axis == 1 ? nrm.y : nrm.z)) = 1.0;
          const double delta = xi[backing_axis] + r - backing_at;
          const contact::ContactForce c =
              contact::evaluate_contact(backing_law, delta, r, m, nrm, vi + cross(r * wi, nrm) - plate_v, wi, spring, dt);
          f += c.force;
          tq += cross(r * nrm, c.tangential);
          Kokkos::atomic_add(&backing_force(0), -c.force.x);
          Kokkos::atomic_add(&backing_force(1), -c.force.y);
          Kokkos::atomic_add(&backing_force(2), -c.force.z);
        }
        p.f(i, 0) = f.x; p.f(i, 1) = f.y; p.f(i, 2) = f.z;
        p.t(i, 0) = tq.x; p.t(i, 1) = tq.y; p.t(i, 2) = tq.z;
  }
};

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
  wall_force_ = Kokkos::View<double* [3], memory_space>("shoal::dem::wall_force", host_walls_.size());

  // Particles
  const std::size_t n = initial.size();
  particles_.allocate(n, mat.density);
  {
    auto hx = Kokkos::create_mirror_view(particles_.x);
    auto hv = Kokkos::create_mirror_view(particles_.v);
    auto hw = Kokkos::create_mirror_view(particles_.w);
    auto hr = Kokkos::create_mirror_view(particles_.radius);
    auto hid = Kokkos::create_mirror_view(particles_.id);
    for (std::size_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) {
        hx(i, c) = initial.position[3 * i + static_cast<std::size_t>(c)];
        const bool moves = !scene.particles.fixed;  // a fixed bed is at rest
        hv(i, c) = moves ? initial.velocity[3 * i + static_cast<std::size_t>(c)] : 0.0;
        hw(i, c) = moves ? initial.angular_velocity[3 * i + static_cast<std::size_t>(c)] : 0.0;
      }
      const double r = initial.radius[i];
      hr(i) = r;
      hid(i) = initial.id[i];
      max_radius_ = std::max(max_radius_, r);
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

  rebuild(scene.neighbors.sort_interval > 0);
  rebuilds_ = 0;
  reorders_ = 0;
  compute_forces();
}

template <class ExecSpace>
void DemSystem<ExecSpace>::reorder_by_cell(Kokkos::View<int*, memory_space>& old_of_new) {
  list_.bin(space_, particles_, box_, 2 * max_radius_ + list_.skin);
  const int n = static_cast<int>(particles_.n);
  old_of_new = Kokkos::View<int*, memory_space>("shoal::dem::old_of_new", n);
  Kokkos::deep_copy(space_, old_of_new, list_.cell_particles);
  apply_row_map(old_of_new);
  ++reorders_;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::apply_row_map(const Kokkos::View<int*, memory_space>& old_of_new) {
  auto& p = particles_;
  for (auto* v : {&p.x, &p.v, &p.w, &p.f, &p.t}) permute_rows(space_, *v, old_of_new);
  permute_rows(space_, p.radius, old_of_new);
  permute_rows(space_, p.id, old_of_new);
  permute_rows(space_, wall_mask_, old_of_new);
  permute_rows(space_, wall_history_, old_of_new);
  permute_rows(space_, wall_rolling_, old_of_new);
  if (grouped_) permute_rows(space_, group_, old_of_new);
  if (hydro_enabled_) {
    permute_rows(space_, hydro_.force, old_of_new);
    permute_rows(space_, hydro_.fluid_velocity, old_of_new);
    permute_rows(space_, hydro_.drag, old_of_new);
    permute_rows(space_, hydro_.impulse, old_of_new);
    permute_rows(space_, hydro_.fluid_fraction, old_of_new);
  }
  if (old_of_new.extent(0) != p.n) {
    p.n = old_of_new.extent(0);
    x_at_build_ = Kokkos::View<float* [3], memory_space>("shoal::dem::position_at_build", p.n);
  }
  ++layout_generation_;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::remember_build_positions() {
  // Single precision suffices: the build position only enters a comparison with skin/2.
  auto x_build = x_at_build_;
  auto x = particles_.x;
  Kokkos::parallel_for(
      "shoal::dem::remember_build_position",
      Kokkos::RangePolicy<ExecSpace>(space_, 0, static_cast<int>(particles_.n)), KOKKOS_LAMBDA(int i) {
        for (int c = 0; c < 3; ++c) x_build(i, c) = static_cast<float>(x(i, c));
      });
  mark_near_walls();
}

template <class ExecSpace>
void DemSystem<ExecSpace>::mark_near_walls() {
  // Between two list builds no grain moves more than skin/2 from its build position (the
  // rebuild rule in step()), so a static wall further than r + skin from it cannot be touched
  // before the next build: the wall pass skips it. From the build positions (not the current
  // ones), so a run restarted from a checkpoint marks the same walls.
  const int n = static_cast<int>(particles_.n);
  if (static_cast<int>(wall_near_.extent(0)) != n)
    wall_near_ = Kokkos::View<int*, memory_space>("shoal::dem::wall_near", n);
  if (walls_.extent(0) == 0) return;
  auto near = wall_near_;
  auto x_build = x_at_build_;
  auto radius = particles_.radius;
  auto walls = walls_;
  const int nw = static_cast<int>(walls_.extent(0));
  const double reach = list_.skin, time = time_;
  Kokkos::parallel_for(
      "shoal::dem::mark_near_walls", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) {
        const Vec3 xi{x_build(i, 0), x_build(i, 1), x_build(i, 2)};
        int bits = 0;
        for (int k = 0; k < nw; ++k) {
          Vec3 nrm;  // geometry only: a removed gate counts as near, it is skipped anyway
          if (walls(k).overlap(xi, radius(i) + reach, time, nrm) > 0) bits |= 1 << k;
        }
        near(i) = bits;
      });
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
  if (kept == n) return 0;
  Kokkos::View<int*, memory_space> old_of_new("shoal::dem::old_of_new", kept);
  Kokkos::deep_copy(space_, old_of_new, Kokkos::subview(kept_rows, std::make_pair(0, kept)));
  apply_row_map(old_of_new);
  // The new list finds the springs of every surviving pair through old_of_new.
  list_.build(space_, particles_, box_, max_radius_, old_of_new);
  remember_build_positions();
  compute_forces(false);  // the removed grains no longer push: forces for the next kick
  return static_cast<std::size_t>(n - kept);
}

template <class ExecSpace>
void DemSystem<ExecSpace>::rebuild(bool reorder) {
  const int n = static_cast<int>(particles_.n);
  auto x = particles_.x;
  const Box b = box_;
  Kokkos::parallel_for(
      "shoal::dem::wrap_periodic", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) {
        for (int a = 0; a < 3; ++a) x(i, a) = b.wrap(a, x(i, a));
      });
  Kokkos::View<int*, memory_space> old_of_new;
  if (reorder || wants_slab_phases()) reorder_by_cell(old_of_new);
  list_.build(space_, particles_, box_, max_radius_, old_of_new);
  remember_build_positions();
  ++rebuilds_;
}

template <class ExecSpace>
auto DemSystem<ExecSpace>::make_walls(double time, bool advance_springs) {
  GrainWalls<ParticleSet<memory_space>, Hydrodynamics, decltype(walls_), decltype(wall_history_), decltype(wall_mask_),
             decltype(wall_force_), decltype(group_), decltype(backing_force_)>
      w{particles_, hydro_, walls_, wall_history_, wall_mask_, wall_force_, group_, backing_force_, grain_law_, box_};
  w.nw = static_cast<int>(walls_.extent(0));
  w.g0 = gravity_[0];
  w.g1 = gravity_[1];
  w.g2 = gravity_[2];
  w.dt = dt_;
  w.time = time;
  w.update = advance_springs;  // false: re-evaluate, leave every spring as it is
  w.hydro = hydro_enabled_;
  w.explicit_drag = hydro_enabled_ && hydro_explicit_;
  w.backing = grouped_ && plate_.servo;
  w.backing_axis = plate_.axis;
  w.backing_at = plate_.backing + plate_.position;
  w.plate_v = Vec3{plate_.velocity[0], plate_.velocity[1], plate_.velocity[2]};
  w.wall_roll = wall_rolling_;
  w.rolling = rolling_springs_;
  w.wall_near = wall_near_;
  w.always = always_walls_;
  w.cull = cull_walls_;
  // The pass sums the walls' and the backing plane's forces afresh.
  Kokkos::deep_copy(space_, wall_force_, 0.0);
  if (w.backing) Kokkos::deep_copy(space_, backing_force_, 0.0);
  return w;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::compute_forces(bool advance_springs, bool walls_done) {
  if (aids_on_ && time_ >= scene_.contact.aids_until) {
    // The aids come off: every force evaluated at t >= aids_until is the scene's own law.
    // Decided here, by the time of the evaluation alone, so a run restarted from a
    // checkpoint evaluates the same law at every step as the run that never stopped.
    set_grain_friction(scene_.contact.friction, scene_.contact.rolling_friction);
    aids_on_ = false;
  }
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  if (!walls_done) {
    const auto grain_walls = make_walls(time_, advance_springs);
    Kokkos::parallel_for(
        "shoal::dem::walls_and_gravity", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
        KOKKOS_LAMBDA(int i) { grain_walls(i); });
  }
  const double dt = dt_;

  ContactSweep<memory_space> sweep{p,        list_.offsets, list_.neighbors, list_.history,
                                   grain_law_, box_,          dt,              advance_springs,
                                   list_.rolling_history, list_.rolling};
  sweep.lanes = contact_lanes_ && ContactSweep<memory_space>::template lanes_apply<ExecSpace>(grain_law_);
  contact_lanes_used_ = sweep.lanes;
  sweep.reactions = list_.half;
  // Work items of the unphased passes: runs of rows_per_item() rows.
  const int per_item = sweep.rows_per_item();
  const int items = (n + per_item - 1) / per_item;
  const AddToGrain<decltype(p.f), decltype(p.t)> own{p.f, p.t};
  // Host half list: slabs of grains along one axis (see NeighborList::slabs) write only
  // their own grains and their neighbour slabs' edges, so slabs of one parity run at
  // once: two phases, no atomics and no per-thread force copies. Needs the grains in
  // cell order at this build and a slab per thread in each phase; otherwise a ScatterView.
  int slabs = 0;
  if (wants_slab_phases() && n > 0) {
    const int threads = std::max(1, static_cast<int>(space_.concurrency()));
    if (threads == 1 || list_.slabs >= 2 * threads) slabs = list_.slabs;
  }
  phased_contacts_ = slabs > 0;
  if (phased_contacts_) {
    if (scatter_generation_ != 0) {  // free the per-thread copies of an earlier fallback
      scatter_f_ = vector_scatter();
      scatter_t_ = vector_scatter();
      scatter_generation_ = 0;
    }
    const auto slab_start = list_.slab_start;
    for (int colour = 0; colour < 2; ++colour) {
      const int count = (slabs - colour + 1) / 2;
      Kokkos::parallel_for(
          "shoal::dem::contacts_half_phased",
          Kokkos::RangePolicy<ExecSpace, Kokkos::Schedule<Kokkos::Dynamic>>(space_, 0, count),
          KOKKOS_LAMBDA(int m) {
            const int s = 2 * m + colour;
            auto reaction = [&](int j, const PairResult& r) { own.react(j, r); };
            sweep.rows(slab_start(s), slab_start(s + 1), reaction, own);
          });
    }
  } else if (list_.half) {
    // Half list: Newton's third law through a ScatterView (duplicated per thread on CPUs).
    // Re-made only when reordering replaced f and t (an atomic ScatterView wraps them).
    if (scatter_generation_ != layout_generation_) {
      scatter_f_ = vector_scatter(p.f);
      scatter_t_ = vector_scatter(p.t);
      scatter_generation_ = layout_generation_;
    }
    // reset_except keeps the wall and gravity forces already in f and t.
    scatter_f_.reset_except(p.f);
    scatter_t_.reset_except(p.t);
    auto f_scatter = scatter_f_;
    auto t_scatter = scatter_t_;
    Kokkos::parallel_for(
        "shoal::dem::contacts_half", Kokkos::RangePolicy<ExecSpace>(space_, 0, items), KOKKOS_LAMBDA(int item) {
          auto fa = f_scatter.access();
          auto ta = t_scatter.access();
          const AddToGrain<decltype(fa)&, decltype(ta)&> sums{fa, ta};
          auto reaction = [&](int j, const PairResult& r) { sums.react(j, r); };
          sweep.rows_of_item(item, per_item, n, reaction, sums);
        });
    Kokkos::Experimental::contribute(p.f, f_scatter);
    Kokkos::Experimental::contribute(p.t, t_scatter);
  } else {
    // Full list: every grain sums its own contacts; no atomics.
    Kokkos::parallel_for(
        "shoal::dem::contacts_full", Kokkos::RangePolicy<ExecSpace>(space_, 0, items), KOKKOS_LAMBDA(int item) {
          auto nothing = [](int, const PairResult&) {};
          sweep.rows_of_item(item, per_item, n, nothing, own);
        });
  }
}

namespace {
/// One grain's kick of length h, shared by kick() and kick_drift(): v' = (v + h F/m + (h beta/m) u_f)
/// / (1 + h beta/m) with the drag semi-implicit (explicit drag is already in F), and the
/// impulse the fluid gave (drag and dynamic-pressure force; buoyancy excluded) booked for the
/// coupling's momentum settlement.
template <class Particles, class Hydro, class Groups>
struct GrainKick {
  Particles p;
  Hydro hy;
  Groups group;  // empty: every grain is free
  bool semi_implicit = false, book = false, grouped = false;
  double buoyancy = 0;  // rho_f 4/3 pi
  double g[3] = {0, 0, 0};
  double plate_v[3] = {0, 0, 0};

  /// `kicks` kicks of h in a row (the deferred closing half kick and the opening one); the
  /// grain's new velocity also into `v_out`. The views are read once and written once: a
  /// loop over components that stored into one view and read the next went through memory
  /// for every component (the compiler cannot prove the views apart), half of this pass's
  /// time on the wet columns.
  KOKKOS_INLINE_FUNCTION void operator()(int i, double h, int kicks = 1) const {
    Vec3 v;
    (*this)(i, h, kicks, v);
  }

  KOKKOS_INLINE_FUNCTION void operator()(int i, double h, int kicks, Vec3& v_out) const {
    if (grouped && group(i) != 0) {  // fixed grains rest, plate grains move with the plate
      const bool plate = group(i) == 2;
      for (int c = 0; c < 3; ++c) {
        p.v(i, c) = plate ? plate_v[c] : 0.0;
        p.w(i, c) = 0.0;
      }
      v_out = plate ? Vec3{plate_v[0], plate_v[1], plate_v[2]} : Vec3{};
      return;
    }
    const double a = h / p.mass(i), b = h / p.inertia(i);
    const double drag = (semi_implicit || book) ? hy.drag(i) : 0.0;
    const double k = semi_implicit ? a * drag : 0.0;
    const double r = p.radius(i);
    double v[3], w[3], f[3], t[3], uf[3] = {0, 0, 0}, imp[3] = {0, 0, 0}, hf[3] = {0, 0, 0};
    for (int c = 0; c < 3; ++c) {
      v[c] = p.v(i, c);
      w[c] = p.w(i, c);
      f[c] = p.f(i, c);
      t[c] = p.t(i, c);
      if (semi_implicit || book) uf[c] = hy.fluid_velocity(i, c);
      if (book) {
        imp[c] = hy.impulse(i, c);
        hf[c] = hy.force(i, c);
      }
    }
    for (int kick = 0; kick < kicks; ++kick)
      for (int c = 0; c < 3; ++c) {
        const double v0 = v[c];
        const double target = semi_implicit ? k * uf[c] : 0.0;
        v[c] = (v0 + a * f[c] + target) / (1 + k);
        w[c] += b * t[c];
        // explicit drag: at the velocity before the kick (what the force held, to O(h))
        if (book) imp[c] += h * (hf[c] + buoyancy * r * r * r * g[c] + drag * (uf[c] - (semi_implicit ? v[c] : v0)));
      }
    for (int c = 0; c < 3; ++c) {
      p.v(i, c) = v[c];
      p.w(i, c) = w[c];
      if (book) hy.impulse(i, c) = imp[c];
    }
    v_out = Vec3{v[0], v[1], v[2]};
  }
};
}  // namespace

template <class ExecSpace>
auto DemSystem<ExecSpace>::make_kick() const {
  GrainKick<ParticleSet<memory_space>, Hydrodynamics, Kokkos::View<int*, memory_space>> k{particles_, hydro_,
                                                                                        group_};
  k.grouped = grouped_;
  for (int c = 0; c < 3; ++c) k.plate_v[c] = plate_.velocity[c];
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
  const auto grain_kick = make_kick();
  Kokkos::parallel_for(
      "shoal::dem::kick", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) { grain_kick(i, h); });
}

template <class ExecSpace>
double DemSystem<ExecSpace>::kick_drift(bool with_walls) {
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  auto x0 = x_at_build_;
  // Velocity Verlet's closing half kick of the previous step is deferred into
  // this one (one pass over the grains less); synchronize() applies it on demand.
  // Deferred or not, it is the same half kick in the same order (not one kick of dt, which
  // rounds differently and, with the semi-implicit drag, is another scheme): a step gives
  // the same bits whether or not something observed the velocities before it (a log row,
  // a frame, a checkpoint), so a restarted run goes on exactly as the uninterrupted one.
  const double h = (euler_ ? 1.0 : 0.5) * dt_;
  const bool closing_half = !euler_ && velocities_lag_;
  velocities_lag_ = false;
  const double dt = dt_;
  const auto grain_kick = make_kick();
  // Walls and body forces at the new positions; without them an empty functor (make_walls
  // zeroes the wall-force sums, which compute_forces then does itself).
  const auto grain_walls = with_walls ? make_walls(time_ + dt_, true) : decltype(make_walls(0.0, true)){};
  double max_disp2 = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::kick_drift", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        Vec3 v;
        grain_kick(i, h, closing_half ? 2 : 1, v);
        const double x[3] = {p.x(i, 0) + dt * v.x, p.x(i, 1) + dt * v.y, p.x(i, 2) + dt * v.z};
        double d2 = 0;
        for (int c = 0; c < 3; ++c) {
          p.x(i, c) = x[c];
          const double d = x[c] - x0(i, c);
          d2 += d * d;
        }
        if (d2 > m) m = d2;
        if (with_walls) grain_walls(i);
      },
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
  const double max_disp2 = kick_drift(fuse_walls_);
  times_.integrate += elapsed_and_reset(timer);
  time_ += dt_;
  const double half_skin = 0.5 * list_.skin;
  if (max_disp2 > half_skin * half_skin) {
    const auto interval = scene_.neighbors.sort_interval;
    rebuild(interval > 0 && rebuilds_ % interval == 0);
    shoal::fence(space_, "shoal::dem::rebuild");
    times_.neighbor += elapsed_and_reset(timer);
  }
  compute_forces(true, fuse_walls_);  // fused: walls and body forces done in the kick-drift pass
  shoal::fence(space_, "shoal::dem::forces");
  times_.contact += elapsed_and_reset(timer);
  if (grouped_) update_plate();
  if (!euler_) velocities_lag_ = true;  // closing half kick deferred (see kick_drift)
  ++steps_;
}

template <class ExecSpace>
double DemSystem<ExecSpace>::max_speed() {
  synchronize();
  const auto v = particles_.v;
  double m2 = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::max_speed", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i, double& m) {
        const double s2 = v(i, 0) * v(i, 0) + v(i, 1) * v(i, 1) + v(i, 2) * v(i, 2);
        if (s2 > m) m = s2;
      },
      Kokkos::Max<double>(m2));
  return std::sqrt(m2);
}

template <class ExecSpace>
double DemSystem<ExecSpace>::min_relaxation_time() {
  if (!hydro_enabled_ || particles_.n == 0) return std::numeric_limits<double>::infinity();
  const auto p = particles_;
  const auto drag = hydro_.drag;
  double t = std::numeric_limits<double>::infinity();
  Kokkos::parallel_reduce(
      "shoal::dem::min_relaxation_time", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i, double& m) {
        if (drag(i) > 0) {
          const double tau = p.mass(i) / drag(i);
          if (tau < m) m = tau;
        }
      },
      Kokkos::Min<double>(t));
  return t;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::synchronize() {
  if (!velocities_lag_) return;
  kick(0.5);
  velocities_lag_ = false;
}

template <class ExecSpace>
Diagnostics DemSystem<ExecSpace>::diagnostics() {
  synchronize();
  Diagnostics d;
  const int n = static_cast<int>(particles_.n);
  auto p = particles_;
  const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
  Kokkos::parallel_reduce(
      "shoal::dem::kinetic_translational", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& s) {
        s += 0.5 * p.mass(i) * (p.v(i, 0) * p.v(i, 0) + p.v(i, 1) * p.v(i, 1) + p.v(i, 2) * p.v(i, 2));
      },
      d.kinetic_translational);
  Kokkos::parallel_reduce(
      "shoal::dem::kinetic_rotational", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& s) {
        s += 0.5 * p.inertia(i) * (p.w(i, 0) * p.w(i, 0) + p.w(i, 1) * p.w(i, 1) + p.w(i, 2) * p.w(i, 2));
      },
      d.kinetic_rotational);
  Kokkos::parallel_reduce(
      "shoal::dem::potential_gravity", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& s) { s -= p.mass(i) * (g0 * p.x(i, 0) + g1 * p.x(i, 1) + g2 * p.x(i, 2)); },
      d.potential_gravity);
  double max_speed2 = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::max_speed", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        const double s2 = p.v(i, 0) * p.v(i, 0) + p.v(i, 1) * p.v(i, 1) + p.v(i, 2) * p.v(i, 2);
        if (s2 > m) m = s2;
      },
      Kokkos::Max<double>(max_speed2));
  d.max_speed = std::sqrt(std::max(0.0, max_speed2));  // 0 grains: the Max identity is -inf

  // Pair contacts: count, elastic energy, largest relative overlap.
  auto offsets = list_.offsets;
  auto nbr = list_.neighbors;
  const Box box = box_;
  const contact::PairLaw law = grain_law_;
  const double pair_weight = list_.half ? 1.0 : 0.5;
  std::int64_t contacts = 0;
  double elastic = 0, max_ratio = 0;
  auto pair_energy = KOKKOS_LAMBDA(const contact::PairLaw& l, double delta, double r_eff) {
    double force, stiffness;
    l.normal_elastic(delta, r_eff, force, stiffness);
    // Hertz: U = (2/5) F delta; linear: U = (1/2) F delta.
    return (l.model == contact::Model::hertz_mindlin ? 0.4 : 0.5) * force * delta;
  };
  Kokkos::parallel_reduce(
      "shoal::dem::pair_diagnostics", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, std::int64_t& count, double& energy) {
        for (int k = offsets(i); k < offsets(i + 1); ++k) {
          const int j = neighbor_index(nbr(k));
          const Vec3 dx = box.separation(load(p.x, i), load(p.x, j));
          const double delta = p.radius(i) + p.radius(j) - norm(dx);
          if (delta > 0) {
            ++count;
            energy += pair_weight * pair_energy(law, delta, p.radius(i) * p.radius(j) / (p.radius(i) + p.radius(j)));
          }
        }
      },
      contacts, elastic);
  Kokkos::parallel_reduce(
      "shoal::dem::max_overlap", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        for (int k = offsets(i); k < offsets(i + 1); ++k) {
          const int j = neighbor_index(nbr(k));
          const Vec3 dx = box.separation(load(p.x, i), load(p.x, j));
          const double delta = p.radius(i) + p.radius(j) - norm(dx);
          const double ratio = delta / shoal::min(p.radius(i), p.radius(j));
          if (ratio > m) m = ratio;
        }
      },
      Kokkos::Max<double>(max_ratio));
  // Walls: elastic energy and overlap.
  auto walls = walls_;
  const int nw = static_cast<int>(walls_.extent(0));
  const double time = time_;
  double wall_elastic = 0, wall_ratio = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::wall_energy", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& energy) {
        for (int k = 0; k < nw; ++k) {
          Vec3 nrm;
          const double delta = walls(k).active(time) ? walls(k).overlap(load(p.x, i), p.radius(i), time, nrm) : -1.0;
          if (delta > 0) energy += pair_energy(walls(k).law, delta, p.radius(i));
        }
      },
      wall_elastic);
  Kokkos::parallel_reduce(
      "shoal::dem::wall_overlap", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        for (int k = 0; k < nw; ++k) {
          Vec3 nrm;
          const double delta = walls(k).active(time) ? walls(k).overlap(load(p.x, i), p.radius(i), time, nrm) : -1.0;
          if (delta / p.radius(i) > m) m = delta / p.radius(i);
        }
      },
      Kokkos::Max<double>(wall_ratio));
  d.contacts = list_.half ? contacts : contacts / 2;
  d.potential_elastic = elastic + wall_elastic;
  d.coordination = n > 0 ? 2.0 * static_cast<double>(d.contacts) / n : 0.0;
  d.max_overlap_ratio = std::max({0.0, max_ratio, wall_ratio});  // 0 when nothing touches

  auto hf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), wall_force_);
  d.wall_force.resize(hf.extent(0));
  for (std::size_t k = 0; k < hf.extent(0); ++k) d.wall_force[k] = {hf(k, 0), hf(k, 1), hf(k, 2)};
  return d;
}

template <class ExecSpace>
DepositProfile DemSystem<ExecSpace>::deposit_profile(int flow_axis, int up_axis, double bin, double packing,
                                                     double threshold, int median_bins) {
  DepositProfile out;
  out.bin = bin;
  out.front = box_.lo[flow_axis];
  const int n = static_cast<int>(particles_.n);
  const double lo = box_.lo[flow_axis];
  const int nbins = std::max(1, static_cast<int>(std::ceil(box_.length[flow_axis] / bin)));
  Kokkos::View<double*, memory_space> volume("shoal::dem::deposit_volume", nbins);
  auto p = particles_;
  Kokkos::parallel_for(
      "shoal::dem::deposit_histogram", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) {
        const double r = p.radius(i);
        const int k = shoal::clamp(static_cast<int>(shoal::floor((p.x(i, flow_axis) - lo) / bin)), 0, nbins - 1);
        Kokkos::atomic_add(&volume(k), 4.0 / 3.0 * pi * r * r * r);
      });
  double top = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::deposit_height", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        const double h = p.x(i, up_axis) + p.radius(i);
        if (h > m) m = h;
      },
      Kokkos::Max<double>(top));
  out.height = n > 0 ? top - box_.lo[up_axis] : 0.0;
  const int across = 3 - flow_axis - up_axis;
  const double bin_area = bin * box_.length[across];
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), volume);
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
  return h;
}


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
  const int n = static_cast<int>(particles_.n);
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
void DemSystem<ExecSpace>::save_state(io::Checkpoint& c) {
  synchronize();
  c.set("dem.time", time_);
  c.set_int("dem.steps", steps_);
  c.set_int("dem.rebuilds", rebuilds_);
  c.set_int("dem.reorders", reorders_);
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
  c.reals["dem.wall_force"] = io::flat_reals(wall_force_);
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
  {
    std::vector<double> walls;
    for (const auto& w : host_walls_) walls.insert(walls.end(), {w.position, w.drift[w.axis]});
    c.reals["dem.wall_positions"] = walls;
  }
  if (grouped_) {
    c.ints["dem.group"] = io::flat_ints(group_);
    c.reals["dem.plate"] = {plate_.velocity[0], plate_.velocity[1], plate_.velocity[2], plate_.position,
                            plate_.force[0],    plate_.force[1],    plate_.force[2],    plate_.backing};
  }
  if (hydro_enabled_) {
    c.reals["dem.hydro.force"] = io::flat_reals(hydro_.force);
    c.reals["dem.hydro.fluid_velocity"] = io::flat_reals(hydro_.fluid_velocity);
    c.reals["dem.hydro.drag"] = io::flat_reals(hydro_.drag);
    c.reals["dem.hydro.impulse"] = io::flat_reals(hydro_.impulse);
    c.reals["dem.hydro.fluid_fraction"] = io::flat_reals(hydro_.fluid_fraction);
  }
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
  const auto& saved_id = c.int_array("dem.id");
  const int n = static_cast<int>(particles_.n);
  if (static_cast<int>(saved_id.size()) != n)
    throw std::runtime_error("shoal::io: the checkpoint holds another number of grains than the system");
  time_ = c.real("dem.time");
  steps_ = c.integer("dem.steps");
  // Rows here (sorted by the constructor) -> rows of the checkpoint, by id.
  std::unordered_map<std::int64_t, int> saved_row;
  saved_row.reserve(saved_id.size());
  for (int k = 0; k < n; ++k) saved_row[saved_id[std::size_t(k)]] = k;
  auto hid = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.id);
  Kokkos::View<int*, memory_space> old_of_new("shoal::dem::restart_rows", n);
  auto hmap = Kokkos::create_mirror_view(old_of_new);
  for (int k = 0; k < n; ++k) {
    const auto it = saved_row.find(hid(k));
    if (it == saved_row.end()) throw std::runtime_error("shoal::io: checkpoint and system grains differ (ids)");
    hmap(k) = it->second;
  }
  // A checkpoint with the build positions is continued exactly: the grains go back to its
  // rows (the constructor sorted them by cell now, the run had them in the order of its last
  // reorder) and keep its list, springs, build positions and slabs, so every sum runs in the
  // same order as in the run that wrote it. Older checkpoints: the list is rebuilt in the
  // constructor's order (the same contacts and springs; the sums in another order).
  const bool exact = c.has("dem.x_at_build") && c.has("dem.list.slabs");
  if (exact) {
    Kokkos::View<int*, memory_space> ours_of_saved("shoal::dem::restart_rows_inverse", n);
    auto hinv = Kokkos::create_mirror_view(ours_of_saved);
    for (int k = 0; k < n; ++k) hinv(hmap(k)) = k;
    Kokkos::deep_copy(ours_of_saved, hinv);
    apply_row_map(ours_of_saved);  // rows now those of the checkpoint
    for (int k = 0; k < n; ++k) hmap(k) = k;
  }
  Kokkos::deep_copy(old_of_new, hmap);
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
  if (exact) {
    io::fill_from(x_at_build_, c.array("dem.x_at_build"), "dem.x_at_build");
    mark_near_walls();
    list_.slabs = static_cast<int>(c.integer("dem.list.slabs"));
    if (list_.slabs > 0) {
      const auto& ss = c.int_array("dem.list.slab_start");
      list_.slab_start = typename NeighborList<ExecSpace>::int_view("shoal::dem::slab_start", ss.size());
      io::fill_from(list_.slab_start, ss, "dem.list.slab_start");
    }
  } else {
    list_.build(space_, particles_, box_, max_radius_, old_of_new);
    remember_build_positions();
  }
  rebuilds_ = static_cast<int>(c.integer("dem.rebuilds"));
  reorders_ = static_cast<int>(c.integer("dem.reorders"));
  // Per-grain arrays: filled in the checkpoint's rows, then put in ours.
  auto restore_rows = [&](auto& view, const std::string& key, bool integer) {
    using V = std::decay_t<decltype(view)>;
    V tmp;
    if constexpr (V::rank == 1) tmp = V(view.label(), view.extent(0));
    else if constexpr (V::rank_dynamic == 2) tmp = V(view.label(), view.extent(0), view.extent(1));
    else tmp = V(view.label(), view.extent(0));
    if (integer) io::fill_from(tmp, c.int_array(key), key);
    else io::fill_from(tmp, c.array(key), key);
    permute_rows(space_, tmp, old_of_new);
    view = tmp;
  };
  restore_rows(wall_history_, "dem.wall_history", false);
  if (rolling_springs_ && c.has("dem.wall_rolling_history"))
    restore_rows(wall_rolling_, "dem.wall_rolling_history", false);
  else if (rolling_springs_)
    Kokkos::deep_copy(space_, wall_rolling_, 0.0f);  // the constructor's force pass loaded them
  restore_rows(wall_mask_, "dem.wall_mask", true);
  if (c.has("dem.wall_positions")) {
    const auto& wp = c.array("dem.wall_positions");
    for (std::size_t k = 0; k < host_walls_.size() && 2 * k + 1 < wp.size(); ++k)
      move_wall(int(k), wp[2 * k], wp[2 * k + 1]);
  }
  if (c.has("dem.group")) {
    group_ = Kokkos::View<int*, memory_space>("shoal::dem::group", particles_.n);
    restore_rows(group_, "dem.group", true);
    grouped_ = true;
    const auto& pl = c.array("dem.plate");
    for (int a = 0; a < 3; ++a) {
      plate_.velocity[a] = pl.at(std::size_t(a));
      plate_.force[a] = pl.at(std::size_t(4 + a));
    }
    plate_.position = pl.at(3);
    plate_.backing = pl.at(7);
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
  io::fill_from(wall_force_, c.array("dem.wall_force"), "dem.wall_force");
  velocities_lag_ = false;
  ++layout_generation_;  // the per-thread scatter copies follow the new arrays
}

template <class ExecSpace>
void DemSystem<ExecSpace>::hydro_force_changed(const Kokkos::View<double* [3], memory_space>& previous) {
  if (hydro_explicit_) {  // the drag is inside f too: evaluate everything again
    compute_forces(false);
    return;
  }
  auto f = particles_.f;
  const auto now = hydro_.force;
  Kokkos::parallel_for(
      "shoal::dem::hydro_force_changed", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(particles_.n)),
      KOKKOS_LAMBDA(int i) {
        for (int c = 0; c < 3; ++c) f(i, c) += now(i, c) - previous(i, c);
      });
}

template <class ExecSpace>
void DemSystem<ExecSpace>::enable_hydrodynamics(bool explicit_drag, double fluid_density) {
  hydro_explicit_ = explicit_drag;
  fluid_density_ = fluid_density;
  if (hydro_enabled_) return;
  const std::size_t n = particles_.n;
  hydro_.force = Kokkos::View<double* [3], memory_space>("shoal::dem::hydro_force", n);
  hydro_.fluid_velocity = Kokkos::View<double* [3], memory_space>("shoal::dem::fluid_velocity_at_grain", n);
  hydro_.drag = Kokkos::View<double*, memory_space>("shoal::dem::drag_coefficient", n);
  hydro_.impulse = Kokkos::View<double* [3], memory_space>("shoal::dem::hydro_impulse", n);
  hydro_.fluid_fraction = Kokkos::View<double*, memory_space>("shoal::dem::fluid_fraction_at_grain", n);
  hydro_enabled_ = true;
}

template <class ExecSpace>
HydroDiagnostics DemSystem<ExecSpace>::hydro_diagnostics() {
  HydroDiagnostics d;
  if (!hydro_enabled_ || particles_.n == 0) return d;
  synchronize();
  auto p = particles_;
  auto hy = hydro_;
  const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
  const bool drag_in_f = hydro_explicit_;
  double sums[3] = {0, 0, 0}, maxima[3] = {0, 0, 0};
  Kokkos::parallel_reduce(
      "shoal::dem::hydro_diagnostics", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)),
      KOKKOS_LAMBDA(int i, double& s0, double& s1, double& s2, double& m0, double& m1, double& m2) {
        const double m = p.mass(i), g[3] = {g0, g1, g2};
        double drag2 = 0, pres2 = 0, rest2 = 0;
        for (int c = 0; c < 3; ++c) {
          const double dv = hy.drag(i) * (hy.fluid_velocity(i, c) - p.v(i, c));
          const double pf = hy.force(i, c);
          const double rest = p.f(i, c) - m * g[c] - pf - (drag_in_f ? dv : 0.0);
          drag2 += dv * dv;
          pres2 += pf * pf;
          rest2 += rest * rest;
        }
        const double a = sqrt(drag2), b = sqrt(pres2), c = sqrt(rest2);
        s0 += a;
        s1 += b;
        s2 += c;
        if (a > m0) m0 = a;
        if (b > m1) m1 = b;
        if (c > m2) m2 = c;
      },
      sums[0], sums[1], sums[2], Kokkos::Max<double>(maxima[0]), Kokkos::Max<double>(maxima[1]),
      Kokkos::Max<double>(maxima[2]));
  const double n = static_cast<double>(p.n);
  d.drag_mean = sums[0] / n;
  d.pressure_mean = sums[1] / n;
  d.contact_mean = sums[2] / n;
  d.drag_max = maxima[0];
  d.pressure_max = maxima[1];
  d.contact_max = maxima[2];
  return d;
}

template <class ExecSpace>
std::vector<double> DemSystem<ExecSpace>::drag_forces_host() {
  std::vector<double> out(3 * particles_.n, 0.0);
  if (!hydro_enabled_) return out;
  synchronize();
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), particles_.v);
  auto hu = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), hydro_.fluid_velocity);
  auto hb = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), hydro_.drag);
  for (std::size_t i = 0; i < particles_.n; ++i)
    for (std::size_t c = 0; c < 3; ++c) out[3 * i + c] = hb(i) * (hu(i, c) - hv(i, c));
  return out;
}

template <class ExecSpace>
double DemSystem<ExecSpace>::bytes_per_particle() const {
  const double n = static_cast<double>(std::max<std::size_t>(particles_.n, 1));
  double bytes = static_cast<double>(ParticleSet<memory_space>::bytes_per_particle()) * n;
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
Kokkos::View<double* [6], typename ExecSpace::memory_space> DemSystem<ExecSpace>::grain_stress() {
  synchronize();
  const int n = static_cast<int>(particles_.n);
  Kokkos::View<double* [6], memory_space> s("shoal::dem::grain_stress", n);
  auto p = particles_;
  auto walls = walls_;
  auto wall_hist = wall_history_;
  auto wall_mask = wall_mask_;
  const int nw = static_cast<int>(walls_.extent(0));
  const double time = time_, dt = dt_;
  const bool half = list_.half;
  const ContactSweep<memory_space> sweep{p,   list_.offsets, list_.neighbors, list_.history,
                                         grain_law_, box_, dt, false};
  // Adds the symmetric part of b (x) F to row i (atomically: half-list partners add to it too).
  auto add = KOKKOS_LAMBDA(int i, const Vec3& b, const Vec3& f) {
    Kokkos::atomic_add(&s(i, 0), b.x * f.x);
    Kokkos::atomic_add(&s(i, 1), b.y * f.y);
    Kokkos::atomic_add(&s(i, 2), b.z * f.z);
    Kokkos::atomic_add(&s(i, 3), 0.5 * (b.x * f.y + b.y * f.x));
    Kokkos::atomic_add(&s(i, 4), 0.5 * (b.x * f.z + b.z * f.x));
    Kokkos::atomic_add(&s(i, 5), 0.5 * (b.y * f.z + b.z * f.y));
  };
  Kokkos::parallel_for(
      "shoal::dem::grain_stress", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) {
        const double r = p.radius(i), m = p.mass(i);
        const Vec3 xi = load(p.x, i), vi = load(p.v, i), wi = load(p.w, i);
        const int touched = wall_mask(i);
        for (int k = 0; k < nw; ++k) {
          Vec3 nrm;
          double delta;
          contact::ContactForce c;
          Vec3 spring = (touched >> k) & 1 ? Vec3{wall_hist(i, k, 0), wall_hist(i, k, 1), wall_hist(i, k, 2)} : Vec3{};
          if (wall_contact(walls(k), time, dt, xi, vi, wi, r, m, spring, c, nrm, delta))
            add(i, (r - 0.5 * delta) * nrm, c.force);
        }
        Vec3 fi{}, ti{};
        sweep(i, fi, ti, [&](int j, const PairResult& pr) {
          add(i, (r - 0.5 * pr.delta) * pr.normal, pr.force_i);
          if (half) add(j, (-(p.radius(j) - 0.5 * pr.delta)) * pr.normal, -1.0 * pr.force_i);
        });
      });
  return s;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::set_grain_friction(double friction, double rolling_friction) {
  core::ContactSpec spec = scene_.contact;
  spec.rolling_friction = rolling_friction;
  const auto& mat = scene_.particles.material;
  grain_law_ = make_pair_law(spec, mat, mat.youngs_modulus, mat.poisson_ratio, spec.restitution, friction);
}

template <class ExecSpace>
double DemSystem<ExecSpace>::solid_volume() {
  const auto radius = particles_.radius;
  double v = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::solid_volume", Kokkos::RangePolicy<ExecSpace>(space_, 0, static_cast<int>(particles_.n)),
      KOKKOS_LAMBDA(const int i, double& acc) {
        const double r = radius(i);
        acc += 4.0 / 3.0 * M_PI * r * r * r;
      },
      v);
  return v;
}

template <class ExecSpace>
void DemSystem<ExecSpace>::move_wall(int k, double position, double velocity) {
  auto& w = host_walls_.at(std::size_t(k));
  // Once moved, always tested by every grain (its near marks were made where it stood).
  if (position != w.position || velocity != 0) always_walls_ |= 1 << k;
  w.position = position;
  for (double& d : w.drift) d = 0;
  w.drift[w.axis] = velocity;
  auto one = Kokkos::subview(walls_, k);
  auto h = Kokkos::create_mirror_view(one);
  h() = w;
  Kokkos::deep_copy(space_, one, h);
}

template <class ExecSpace>
std::vector<std::array<double, 3>> DemSystem<ExecSpace>::wall_forces() {
  auto hf = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), wall_force_);
  std::vector<std::array<double, 3>> out(hf.extent(0));
  for (std::size_t k = 0; k < hf.extent(0); ++k) out[k] = {hf(k, 0), hf(k, 1), hf(k, 2)};
  return out;
}

template <class ExecSpace>
std::array<std::size_t, 2> DemSystem<ExecSpace>::assign_groups(int axis, double bottom, double top) {
  synchronize();
  const int n = static_cast<int>(particles_.n);
  group_ = Kokkos::View<int*, memory_space>("shoal::dem::group", n);
  auto group = group_;
  auto x = particles_.x;
  std::size_t fixed = 0, plate = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::assign_groups", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, std::size_t& nf, std::size_t& np) {
        const double y = x(i, axis);
        group(i) = y < bottom ? 1 : (y > top ? 2 : 0);
        nf += group(i) == 1;
        np += group(i) == 2;
      },
      fixed, plate);
  grouped_ = true;
  plate_.axis = axis;
  plate_.position = 0;
  double mass = 0;
  auto p = particles_;
  Kokkos::parallel_reduce(
      "shoal::dem::plate_mass", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) { m += group(i) == 2 ? p.mass(i) : 0.0; }, mass);
  plate_.mass = mass;
  double lowest = 1e300;
  Kokkos::parallel_reduce(
      "shoal::dem::plate_backing", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& m) {
        if (group(i) == 2 && x(i, axis) < m) m = x(i, axis);
      },
      Kokkos::Min<double>(lowest));
  plate_.backing = lowest;
  return {fixed, plate};
}

template <class ExecSpace>
void DemSystem<ExecSpace>::update_plate() {
  const int n = static_cast<int>(particles_.n);
  auto group = group_;
  auto f = particles_.f;
  double fx = 0, fy = 0, fz = 0;
  Kokkos::parallel_reduce(
      "shoal::dem::plate_force", Kokkos::RangePolicy<ExecSpace>(space_, 0, n),
      KOKKOS_LAMBDA(int i, double& a, double& b, double& c) {
        if (group(i) == 2) {
          a += f(i, 0);
          b += f(i, 1);
          c += f(i, 2);
        }
      },
      fx, fy, fz);
  auto hb = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), backing_force_);
  plate_.force[0] = fx + hb(0);
  plate_.force[1] = fy + hb(1);
  plate_.force[2] = fz + hb(2);
  const int a = plate_.axis;
  plate_.position += dt_ * plate_.velocity[a];
  if (plate_.servo && plate_.mass > 0) {
    // The pressure pushes the plate towards the assembly (the plate lies on the +axis side).
    plate_.velocity[a] += dt_ * (plate_.force[a] - plate_.pressure * plate_.area) / plate_.mass;
  }
}

#define SHOAL_INSTANTIATE_DEM(SPACE) template class DemSystem<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_DEM)

}  // namespace shoal::dem
