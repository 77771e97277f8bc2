#include "analysis/grain_stress.hpp"

#include "dem/contacts/contact_rows.hpp"
#include "dem/wall_pass.hpp"
#include "kernels/kokkos_compat.hpp"

namespace shoal::analysis {

template <class ExecSpace>
Kokkos::View<double* [6], typename ExecSpace::memory_space> grain_stress(dem::DemSystem<ExecSpace>& dem) {
  using memory_space = typename ExecSpace::memory_space;
  using dem::load;
  using dem::PairResult;
  const ExecSpace space = dem.execution_space();
  const auto p = dem.particles();
  const auto model = dem.force_model();
  auto& list = dem.neighbor_list();
  const int n = static_cast<int>(p.n);
  // A distributed run's list may hold pairs in ghost rows too (both processes evaluate their
  // boundary pairs): such a pair adds to its owned partner here. Where each boundary pair is
  // evaluated once, the ghost rows collect the reactions and go to their owners. The owned
  // rows are returned.
  const int rows = static_cast<int>(dem.local_size());
  Kokkos::View<double* [6], memory_space> s("shoal::analysis::grain_stress", rows);
  auto walls = model.walls;
  auto wall_hist = model.wall_history;
  auto wall_mask = model.wall_mask;
  const int nw = static_cast<int>(walls.extent(0));
  const double time = model.time, dt = model.dt;
  const bool half = list.half;
  const dem::ContactSweep<memory_space> sweep{p,          list.offsets, list.neighbors, list.history,
                                              model.grain_law, model.box, dt,            false};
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
      "shoal::analysis::grain_stress", Kokkos::RangePolicy<ExecSpace>(space, 0, rows), KOKKOS_LAMBDA(int i) {
        const double r = p.radius(i), m = p.mass(i);
        const Vec3 xi = load(p.x, i), vi = load(p.v, i), wi = load(p.w, i);
        const int touched = wall_mask(i);
        for (int k = 0; k < nw && i < n; ++k) {  // a ghost's walls are its owner's
          Vec3 nrm;
          double delta;
          contact::ContactForce c;
          Vec3 spring = (touched >> k) & 1 ? Vec3{wall_hist(i, k, 0), wall_hist(i, k, 1), wall_hist(i, k, 2)} : Vec3{};
          if (dem::wall_contact(walls(k), time, dt, xi, vi, wi, r, m, spring, c, nrm, delta))
            add(i, (r - 0.5 * delta) * nrm, c.force);
        }
        Vec3 fi{}, ti{};
        sweep(i, fi, ti, [&](int j, const PairResult& pr) {
          add(i, (r - 0.5 * pr.delta) * pr.normal, pr.force_i);
          if (half) add(j, (-(p.radius(j) - 0.5 * pr.delta)) * pr.normal, -1.0 * pr.force_i);
        });
      });
  if (rows == n) return s;
  if (dem.boundary_pairs_once()) dem.sum_ghost_rows(s);
  Kokkos::View<double* [6], memory_space> owned("shoal::analysis::grain_stress", n);
  Kokkos::deep_copy(space, owned, Kokkos::subview(s, std::make_pair(0, n), Kokkos::ALL));
  return owned;
}

#define SHOAL_INSTANTIATE_GRAIN_STRESS(SPACE)                                          \
  template Kokkos::View<double* [6], SPACE::memory_space> grain_stress(dem::DemSystem<SPACE>&);
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_GRAIN_STRESS)

}  // namespace shoal::analysis
