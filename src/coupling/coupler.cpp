#include "coupling/coupler.hpp"

#include <Kokkos_ScatterView.hpp>
#include <Kokkos_Timer.hpp>

#include "kernels/kokkos_compat.hpp"
#include "kernels/transfer/weights.hpp"
#include "parallel/communicator.hpp"
#include "parallel/view_exchange.hpp"

namespace shoal::coupling {

namespace {
constexpr int G = cfd::ghost;

struct GridGeometry {
  double lo[3], h[3];
  int n[3];
  bool periodic[3];
  double width;
};

GridGeometry geometry_of(const cfd::Grid& g, double width) {
  GridGeometry q;
  for (int a = 0; a < 3; ++a) {
    q.lo[a] = g.lo[a];
    q.h[a] = g.h[a];
    q.n[a] = g.n[a];
    q.periodic[a] = g.periodic(a);
  }
  q.width = width;
  return q;
}

KOKKOS_INLINE_FUNCTION void weights_of(const GridGeometry& q, double x, double y, double z, transfer::AxisWeights& wx,
                                       transfer::AxisWeights& wy, transfer::AxisWeights& wz) {
  wx = transfer::axis_weights(x, q.lo[0], q.h[0], q.n[0], q.periodic[0], q.width);
  wy = transfer::axis_weights(y, q.lo[1], q.h[1], q.n[1], q.periodic[1], q.width);
  wz = transfer::axis_weights(z, q.lo[2], q.h[2], q.n[2], q.periodic[2], q.width);
}

/// Calls visit(I, J, K, w) for every cell the transfer kernel of a grain at (x, y, z) touches:
/// the one loop that deposition and interpolation share, so both use the same weights.
template <class Visit>
KOKKOS_INLINE_FUNCTION void for_each_cell(const GridGeometry& q, double x, double y, double z, Visit&& visit) {
  transfer::AxisWeights wx, wy, wz;
  weights_of(q, x, y, z, wx, wy, wz);
  for (int a = 0; a < wx.count; ++a)
    for (int b = 0; b < wy.count; ++b)
      for (int c = 0; c < wz.count; ++c)
        visit(wx.cell[a], wy.cell[b], wz.cell[c], wx.weight[a] * wy.weight[b] * wz.weight[c]);
}
}  // namespace

template <class ExecSpace>
Coupler<ExecSpace>::Coupler(ExecSpace space, const Fluid& fluid, const CouplingSettings& settings)
    : space_(space),
      grid_(fluid.grid()),
      settings_(settings),
      rho_f_(fluid.settings().density),
      mu_f_(fluid.settings().viscosity),
      gravity_(fluid.settings().gravity) {
  const auto& n = grid_.n;
  solid_ = Field("shoal::coupling::solid_volume", n[0], n[1], n[2]);
  beta_ = Field("shoal::coupling::beta", n[0], n[1], n[2]);
  for (int d = 0; d < 3; ++d) beta_v_[d] = Field("shoal::coupling::beta_v", n[0], n[1], n[2]);
}

template <class ExecSpace>
std::array<double, 3> Coupler<ExecSpace>::conserve_momentum(const Particles& p, const VectorView& impulse,
                                                            Fluid& fluid) {
  const auto& n = grid_.n;
  fluid.enable_drag();  // allocates the exchange impulses (zero) before the first fluid step
  if (grain_mass_.extent(0) == 0) {
    grain_mass_ = Field("shoal::coupling::grain_mass", n[0], n[1], n[2]);
    for (int d = 0; d < 3; ++d) excess_[d] = Field("shoal::coupling::excess_momentum", n[0], n[1], n[2]);
  }
  const GridGeometry q = geometry_of(grid_, settings_.kernel_width);
  for (int d = 0; d < 3; ++d) Kokkos::deep_copy(space_, excess_[d], 0.0);
  Kokkos::deep_copy(space_, grain_mass_, 0.0);
  const auto x = p.x, v = p.v;
  const Particles grains = p;
  // 1. The grains' impulses and masses to cells.
  {
    auto sm = scatter(0, grain_mass_);
    auto s0 = scatter(1, excess_[0]);
    auto s1 = scatter(2, excess_[1]);
    auto s2 = scatter(3, excess_[2]);
    const VectorView J = impulse;
    Kokkos::parallel_for(
        "shoal::coupling::grain_impulse_to_cells", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)),
        KOKKOS_LAMBDA(int i) {
          const double m = grains.mass(i);
          auto am = sm.access();
          auto a0 = s0.access();
          auto a1 = s1.access();
          auto a2 = s2.access();
          for_each_cell(q, x(i, 0), x(i, 1), x(i, 2), [&](int I, int K, int L, double wt) {
            am(I, K, L) += wt * m;
            a0(I, K, L) += wt * J(i, 0);
            a1(I, K, L) += wt * J(i, 1);
            a2(I, K, L) += wt * J(i, 2);
          });
        });
    Kokkos::Experimental::contribute(grain_mass_, sm);
    Kokkos::Experimental::contribute(excess_[0], s0);
    Kokkos::Experimental::contribute(excess_[1], s1);
    Kokkos::Experimental::contribute(excess_[2], s2);
    for (const Field* f : {&grain_mass_, &excess_[0], &excess_[1], &excess_[2]}) sum_cells(*f);
  }
  // Faces that carry a velocity along each axis, as [lo, hi) in face numbers 0..n.
  int face_lo[3], face_hi[3];
  for (int d = 0; d < 3; ++d) {
    std::array<int, 3> lo, hi;
    fluid.active_faces(d, lo, hi);
    face_lo[d] = lo[d] - G;
    face_hi[d] = hi[d] - G;
  }
  // 2. The fluid's interphase impulse, face -> the two cells beside it (all of it to the one
  //    cell an open boundary face has). Gathered per cell: no atomics.
  for (int d = 0; d < 3; ++d) {
    const Field ex = excess_[d], fi = fluid.exchange_impulse(d);
    const int nd = n[d], flo = face_lo[d], fhi = face_hi[d];
    const bool periodic = grid_.periodic(d);
    const bool inflow_lo = grid_.bc[2 * d].kind == cfd::FaceKind::inflow;
    const bool inflow_hi = grid_.bc[2 * d + 1].kind == cfd::FaceKind::inflow;
    Kokkos::parallel_for(
        "shoal::coupling::fluid_impulse_to_cells",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {n[0], n[1], n[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          const int c[3] = {i, j, k};
          double sum = 0;
          for (int side = 0; side < 2; ++side) {
            int f = c[d] + side;  // lower face c, upper face c + 1
            if (periodic) f = f % nd;
            const bool inflow = (f == 0 && inflow_lo) || (f == nd && inflow_hi);
            if ((f < flo || f >= fhi) && !inflow) continue;
            // the cell on the other side of this face exists unless it is an open boundary face
            const bool shared = periodic || (f > 0 && f < nd);
            int g[3] = {i + G, j + G, k + G};
            g[d] = f + G;
            sum += (shared ? 0.5 : 1.0) * fi(g[0], g[1], g[2]);
          }
          ex(i, j, k) += sum;
        });
  }
  // 3. One common velocity per cell takes the excess back from grains and fluid.
  const Field eps = fluid.volume_fraction(), mp = grain_mass_;
  const double fluid_cell_mass = rho_f_ * grid_.cell_volume();
  std::array<double, 3> taken{};
  for (int d = 0; d < 3; ++d) {
    const Field ex = excess_[d];
    double sum = 0;
    Kokkos::parallel_reduce(
        "shoal::coupling::common_velocity",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {n[0], n[1], n[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
          const double e = ex(i, j, k);
          acc += e;
          const double total = fluid_cell_mass * eps(i + G, j + G, k + G) + mp(i, j, k);
          ex(i, j, k) = total > 0 ? e / total : 0.0;  // now the cell's velocity shift delta
        },
        sum);
    taken[std::size_t(d)] = sum;
  }
  const Field d0 = excess_[0], d1 = excess_[1], d2 = excess_[2];
  Kokkos::parallel_for(
      "shoal::coupling::shift_grains", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)), KOKKOS_LAMBDA(int i) {
        double s[3] = {0, 0, 0};
        for_each_cell(q, x(i, 0), x(i, 1), x(i, 2), [&](int I, int K, int L, double wt) {
          s[0] += wt * d0(I, K, L);
          s[1] += wt * d1(I, K, L);
          s[2] += wt * d2(I, K, L);
        });
        for (int c = 0; c < 3; ++c) v(i, c) -= s[c];
      });
  // The fluid's share, cell -> its faces that carry a velocity (halves, or all to the one).
  for (int d = 0; d < 3; ++d) {
    const Field delta = excess_[d], u = fluid.velocity(d);
    const int nd = n[d], flo = face_lo[d], fhi = face_hi[d];
    const bool periodic = grid_.periodic(d);
    std::array<int, 3> lo, hi;
    fluid.active_faces(d, lo, hi);
    Kokkos::parallel_for(
        "shoal::coupling::shift_fluid",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          const int f = (d == 0 ? i : (d == 1 ? j : k)) - G;
          auto carries = [&](int face) {
            if (periodic) face = ((face % nd) + nd) % nd;
            return face >= flo && face < fhi;
          };
          double change = 0;
          for (int side = 0; side < 2; ++side) {  // cell below (f - 1) and above (f)
            int cell = f - 1 + side;
            if (periodic) cell = ((cell % nd) + nd) % nd;
            if (cell < 0 || cell >= nd) continue;
            const int other = side == 0 ? f - 1 : f + 1;  // that cell's other face
            int m[3] = {i - G, j - G, k - G};
            m[d] = cell;
            const double share = carries(other) ? 0.5 : 1.0;
            change += share * fluid_cell_mass * eps(m[0] + G, m[1] + G, m[2] + G) * delta(m[0], m[1], m[2]);
          }
          const double e = 0.5 * (eps(i, j, k) + (d == 0 ? eps(i - 1, j, k) : (d == 1 ? eps(i, j - 1, k) : eps(i, j, k - 1))));
          u(i, j, k) -= change / (fluid_cell_mass * e);
        });
  }
  fluid.fill_ghosts();
  fluid.clear_exchange();
  Kokkos::deep_copy(space_, impulse, 0.0);
  return taken;
}

template <class ExecSpace>
void Coupler<ExecSpace>::sum_cells(const Field& field) {
  if (parallel::world().size() == 1) return;
  Kokkos::Timer timer;
  // Every process holds the whole grid and deposited its own grains: the cells' sums over
  // processes (rank order, the same bits on each) make every process step the same fluid.
  parallel::sum_over_processes(space_, field);
  cell_sums_s_ += timer.seconds();
}

template <class ExecSpace>
typename Coupler<ExecSpace>::FieldScatter Coupler<ExecSpace>::scatter(int slot, const Field& field) {
  const auto k = static_cast<std::size_t>(slot);
  if (scatter_targets_[k] != field.data()) {
    scatters_[k] = Kokkos::Experimental::create_scatter_view(field);  // zero contributions
    scatter_targets_[k] = field.data();
  } else {
    scatters_[k].reset();
  }
  return scatters_[k];
}

template <class ExecSpace>
double Coupler<ExecSpace>::deposit_volume(const Particles& p, Fluid& fluid, double lookahead) {
  const GridGeometry q = geometry_of(grid_, settings_.kernel_width);
  Kokkos::deep_copy(space_, solid_, 0.0);
  auto solid_scatter = scatter(4, solid_);
  const auto x = p.x, v = p.v;
  const auto radius = p.radius;
  const double ahead = lookahead;
  Kokkos::parallel_for(
      "shoal::coupling::deposit_volume", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)), KOKKOS_LAMBDA(int i) {
        const double r = radius(i);
        const double volume = 4.0 / 3.0 * shoal::pi * r * r * r;
        auto acc = solid_scatter.access();
        for_each_cell(q, x(i, 0) + ahead * v(i, 0), x(i, 1) + ahead * v(i, 1), x(i, 2) + ahead * v(i, 2),
                      [&](int I, int J, int K, double wt) { acc(I, J, K) += volume * wt; });
      });
  Kokkos::Experimental::contribute(solid_, solid_scatter);
  sum_cells(solid_);
  const Field solid = solid_, eps = fluid.volume_fraction_next();
  const double inv_volume = 1.0 / grid_.cell_volume(), eps_min = settings_.min_fluid_fraction;
  double total = 0;
  long clamped = 0;
  Kokkos::parallel_reduce(
      "shoal::coupling::fluid_fraction",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {grid_.n[0], grid_.n[1], grid_.n[2]}),
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& sum, long& count) {
        const double s = solid(i, j, k);
        sum += s;
        double e = 1 - s * inv_volume;
        if (e < eps_min) {
          e = eps_min;
          ++count;
        }
        eps(i + G, j + G, k + G) = e;
      },
      total, clamped);
  clamped_ = clamped;
  return total;
}

template <class ExecSpace>
void Coupler<ExecSpace>::particle_forces(const Particles& p, const Fluid& fluid, const VectorView& force,
                                         const VectorView& fluid_velocity, const ScalarView& drag,
                                         const ScalarView& fluid_fraction) {
  const bool keep_eps = fluid_fraction.extent(0) == p.n && p.n > 0;
  const GridGeometry q = geometry_of(grid_, settings_.kernel_width);
  const Field u = fluid.velocity(0), v = fluid.velocity(1), w = fluid.velocity(2);
  const Field eps = fluid.volume_fraction_next(), pr = fluid.step_mean_pressure();
  const auto x = p.x, vp = p.v;
  const auto radius = p.radius;
  const drag::DragLaw law = settings_.law;
  const double rho = rho_f_, mu = mu_f_, eps_min = settings_.min_fluid_fraction;
  const double g0 = gravity_[0], g1 = gravity_[1], g2 = gravity_[2];
  // Face kinds for the pressure gradient at cell centres.
  int kind[6];
  for (int f = 0; f < 6; ++f) kind[f] = int(grid_.bc[f].kind);
  const int k0lo = kind[0], k0hi = kind[1], k1lo = kind[2], k1hi = kind[3], k2lo = kind[4], k2hi = kind[5];
  Kokkos::parallel_for(
      "shoal::coupling::particle_forces", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)), KOKKOS_LAMBDA(int i) {
        // grad p' at a cell centre: mean of the two face gradients; a wall face has none,
        // an outlet face sees p' = 0 half a cell out, a periodic one wraps.
        auto face_gradient = [&](int a, int ci, int cj, int ck, int side) {
          const int c[3] = {ci, cj, ck};
          const int nb_index = c[a] + (side ? 1 : -1);
          const int klo = a == 0 ? k0lo : (a == 1 ? k1lo : k2lo), khi = a == 0 ? k0hi : (a == 1 ? k1hi : k2hi);
          const double pc = pr(ci, cj, ck);
          double pn;
          if (nb_index < 0 || nb_index >= q.n[a]) {
            const int kb = nb_index < 0 ? klo : khi;
            if (kb == int(cfd::FaceKind::periodic)) {
              int m[3] = {ci, cj, ck};
              m[a] = nb_index < 0 ? q.n[a] - 1 : 0;
              pn = pr(m[0], m[1], m[2]);
            } else if (kb == int(cfd::FaceKind::outlet)) {
              pn = -pc;
            } else if (kb == int(cfd::FaceKind::inflow) && q.n[a] > 1) {
              // Flow crosses an inflow face: the gradient runs on through it (the interior
              // face's), so grains in the half cell at the inlet feel the pressure drop too.
              int m[3] = {ci, cj, ck};
              m[a] = nb_index < 0 ? 1 : q.n[a] - 2;
              const double pi = pr(m[0], m[1], m[2]);
              return nb_index < 0 ? (pi - pc) / q.h[a] : (pc - pi) / q.h[a];
            } else {
              return 0.0;  // a wall: no flow through it, no gradient across it
            }
          } else {
            int m[3] = {ci, cj, ck};
            m[a] = nb_index;
            pn = pr(m[0], m[1], m[2]);
          }
          return side ? (pn - pc) / q.h[a] : (pc - pn) / q.h[a];
        };
        double uf[3] = {0, 0, 0}, gp[3] = {0, 0, 0}, e = 0;
        for_each_cell(q, x(i, 0), x(i, 1), x(i, 2), [&](int I, int J, int K, double wt) {
          const int gi = I + G, gj = J + G, gk = K + G;
          uf[0] += wt * 0.5 * (u(gi, gj, gk) + u(gi + 1, gj, gk));
          uf[1] += wt * 0.5 * (v(gi, gj, gk) + v(gi, gj + 1, gk));
          uf[2] += wt * 0.5 * (w(gi, gj, gk) + w(gi, gj, gk + 1));
          e += wt * eps(gi, gj, gk);
          for (int d = 0; d < 3; ++d) gp[d] += wt * 0.5 * (face_gradient(d, I, J, K, 0) + face_gradient(d, I, J, K, 1));
        });
        e = max(e, eps_min);
        if (keep_eps) fluid_fraction(i) = e;
        const double r = radius(i), diameter = 2 * r;
        const double volume = 4.0 / 3.0 * shoal::pi * r * r * r;
        double slip2 = 0;
        for (int d = 0; d < 3; ++d) {
          const double s = uf[d] - vp(i, d);
          slip2 += s * s;
        }
        drag(i) = law.coefficient(e, sqrt(slip2), diameter, rho, mu) * volume;
        const double g[3] = {g0, g1, g2};
        for (int d = 0; d < 3; ++d) {
          fluid_velocity(i, d) = uf[d];
          force(i, d) = -volume * (gp[d] + rho * g[d]);  // -V grad p, p = p' + rho g.x
        }
      });
}

template <class ExecSpace>
void Coupler<ExecSpace>::deposit_drag(const Particles& p, const ScalarView& drag, Fluid& fluid) {
  const GridGeometry q = geometry_of(grid_, settings_.kernel_width);
  for (auto* f : {&beta_, &beta_v_[0], &beta_v_[1], &beta_v_[2]}) Kokkos::deep_copy(space_, *f, 0.0);
  if (settings_.two_way) {
    auto sb = scatter(5, beta_);
    auto s0 = scatter(6, beta_v_[0]);
    auto s1 = scatter(7, beta_v_[1]);
    auto s2 = scatter(8, beta_v_[2]);
    const auto x = p.x, vp = p.v;
    const double inv_volume = 1.0 / grid_.cell_volume();
    Kokkos::parallel_for(
        "shoal::coupling::deposit_drag", Kokkos::RangePolicy<ExecSpace>(space_, 0, int(p.n)), KOKKOS_LAMBDA(int i) {
          const double beta = drag(i) * inv_volume;
          auto ab = sb.access();
          auto a0 = s0.access();
          auto a1 = s1.access();
          auto a2 = s2.access();
          for_each_cell(q, x(i, 0), x(i, 1), x(i, 2), [&](int I, int J, int K, double w) {
            const double wt = beta * w;
            ab(I, J, K) += wt;
            a0(I, J, K) += wt * vp(i, 0);
            a1(I, J, K) += wt * vp(i, 1);
            a2(I, J, K) += wt * vp(i, 2);
          });
        });
    Kokkos::Experimental::contribute(beta_, sb);
    Kokkos::Experimental::contribute(beta_v_[0], s0);
    Kokkos::Experimental::contribute(beta_v_[1], s1);
    Kokkos::Experimental::contribute(beta_v_[2], s2);
    for (const Field* f : {&beta_, &beta_v_[0], &beta_v_[1], &beta_v_[2]}) sum_cells(*f);
  }
  fluid.enable_drag();
  // Face value = mean of the two cells it separates (one cell at a wall, the wrap on a periodic axis).
  for (int d = 0; d < 3; ++d) {
    const Field fb = fluid.drag_coefficient(d), fbv = fluid.drag_target(d);
    const Field cb = beta_, cbv = beta_v_[d];
    const int n = grid_.n[d];
    const bool periodic = grid_.periodic(d);
    int hi[3] = {grid_.n[0], grid_.n[1], grid_.n[2]};
    hi[d] += 1;
    Kokkos::parallel_for(
        "shoal::coupling::drag_to_faces",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {hi[0], hi[1], hi[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          const int c[3] = {i, j, k};
          const int f = c[d];
          int up[3] = {i, j, k}, down[3] = {i, j, k};
          down[d] = f - 1;
          if (f == n) up[d] = periodic ? 0 : n - 1;
          if (f == 0) down[d] = periodic ? n - 1 : 0;
          fb(i + G, j + G, k + G) = 0.5 * (cb(up[0], up[1], up[2]) + cb(down[0], down[1], down[2]));
          fbv(i + G, j + G, k + G) = 0.5 * (cbv(up[0], up[1], up[2]) + cbv(down[0], down[1], down[2]));
        });
  }
}

#define SHOAL_INSTANTIATE_COUPLER(SPACE) template class Coupler<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_COUPLER)

}  // namespace shoal::coupling
