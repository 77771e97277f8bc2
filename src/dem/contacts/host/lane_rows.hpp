// The host contact rows in lanes: the touching pairs of a run of rows gathered, branch-free,
// into contact::host_lanes lanes and evaluated side by side (SIMD registers on CPUs). Host
// execution only; the contact pass (contacts/contact_pass.hpp) takes these rows where
// lanes_apply() holds and the portable scalar rows elsewhere.
#pragma once

#include <Kokkos_Core.hpp>

#include "dem/contacts/contact_rows.hpp"
#include "kernels/contact/contact_lanes.hpp"

namespace shoal::dem {

/// Whether the lanes apply to `law`: Hertz-Mindlin without rolling resistance. With the
/// rolling spring model and mu_r = 0 (a specimen's rolling aids came off) the spring carries
/// no torque, so the lanes apply too; they leave the rolling springs of the list as they are
/// (the scalar row would zero them), unused while mu_r = 0 (aids come off once, so mu_r does
/// not rise again in a run).
inline bool lanes_apply(const contact::PairLaw& law) {
  return law.model == contact::Model::hertz_mindlin && law.rolling_friction == 0;
}

/// The rows of `s` with the touching pairs evaluated contact::host_lanes at a time.
/// Reactions: the partners receive reactions (half list), so their force rows are prefetched.
template <class MemorySpace, bool Reactions>
struct LaneRows : ContactSweep<MemorySpace> {
  // The sweep's members by their names: the lane loop and its flush read them as members.
  using Sweep = ContactSweep<MemorySpace>;
  using Sweep::box;
  using Sweep::dt;
  using Sweep::hist;
  using Sweep::law;
  using Sweep::nbr;
  using Sweep::offsets;
  using Sweep::p;
  using Sweep::update_history;
  explicit LaneRows(const Sweep& sweep) : Sweep(sweep) {}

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
  KOKKOS_INLINE_FUNCTION void rows(int begin, int end, Partner& partner, Commit&& commit) const {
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
        if (Reactions) {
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
      this->template row<false>(i, fi, ti, partner);
      commit(i, fi, ti);
    }
#endif
  }

};

}  // namespace shoal::dem
