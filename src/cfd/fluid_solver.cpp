#include "cfd/fluid_solver.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "io/checkpoint_views.hpp"
#include "kernels/kokkos_compat.hpp"
#include "parallel/communicator.hpp"

namespace shoal::cfd {

namespace {

constexpr int G = ghost;

template <class Field>
KOKKOS_FORCEINLINE_FUNCTION double shifted(const Field& f, int i, int j, int k, int a, int s) {
  return f(i + (a == 0) * s, j + (a == 1) * s, k + (a == 2) * s);
}
template <class Field>
KOKKOS_FORCEINLINE_FUNCTION double shifted2(const Field& f, int i, int j, int k, int a, int s, int b, int t) {
  return f(i + (a == 0) * s + (b == 0) * t, j + (a == 1) * s + (b == 1) * t, k + (a == 2) * s + (b == 2) * t);
}
/// p(high cell) - p(low cell) across velocity face (i, j, k) (ghosted indices) of axis a, as the
/// projection sees it: an outlet face has p' = 0 half a cell out (ghost value -p of the cell
/// inside), face 0 of a periodic axis wraps to cell n - 1. Only for faces that carry a velocity.
template <class Field>
KOKKOS_INLINE_FUNCTION double face_pressure_difference(const Field& p, int i, int j, int k, int a, int n,
                                                       bool periodic) {
  int c[3] = {i - G, j - G, k - G};  // cell on the high side of the face
  const int f = c[a];
  int m[3] = {c[0], c[1], c[2]};
  m[a] = f - 1;
  if (f == n) {  // high outlet face
    m[a] = n - 1;
    return -2 * p(m[0], m[1], m[2]);
  }
  const double p_hi = p(c[0], c[1], c[2]);
  if (f == 0) {
    if (!periodic) return 2 * p_hi;  // low outlet face
    m[a] = n - 1;
  }
  return p_hi - p(m[0], m[1], m[2]);
}
/// Compile-time-axis shift, so the stencil's index arithmetic folds away.
template <int A, class Field>
KOKKOS_FORCEINLINE_FUNCTION double at(const Field& f, int i, int j, int k, int s) {
  return f(i + (A == 0) * s, j + (A == 1) * s, k + (A == 2) * s);
}
template <int A, int B, class Field>
KOKKOS_FORCEINLINE_FUNCTION double at2(const Field& f, int i, int j, int k, int s, int t) {
  return f(i + (A == 0) * s + (B == 0) * t, j + (A == 1) * s + (B == 1) * t, k + (A == 2) * s + (B == 2) * t);
}

/// Right-hand side of d(eps u_D)/dt on the D-faces: -div(eps u u_D) + div(eps nu (grad u + grad u^T))_D
/// + eps_face a_body + f_D / rho.
/// div(eps u) of ghosted cell (i, j, k) with eps interpolated to the faces.
template <class Field>
KOKKOS_FORCEINLINE_FUNCTION double flux_divergence(const Field& u, const Field& v, const Field& w, const Field& eps,
                                                   int i, int j, int k, double ih0, double ih1, double ih2) {
  const double e = eps(i, j, k);
  return (0.5 * (e + eps(i + 1, j, k)) * u(i + 1, j, k) - 0.5 * (e + eps(i - 1, j, k)) * u(i, j, k)) * ih0 +
         (0.5 * (e + eps(i, j + 1, k)) * v(i, j + 1, k) - 0.5 * (e + eps(i, j - 1, k)) * v(i, j, k)) * ih1 +
         (0.5 * (e + eps(i, j, k + 1)) * w(i, j, k + 1) - 0.5 * (e + eps(i, j, k - 1)) * w(i, j, k)) * ih2;
}

template <int D, class Field>
struct MomentumRhs {
  Field u0, u1, u2, eps, src, out;
  double inv_h[3];
  double nu, body, inv_rho;
  fluid::Limiter limiter;

  template <int A>
  KOKKOS_FORCEINLINE_FUNCTION const Field& vel() const {
    return A == 0 ? u0 : (A == 1 ? u1 : u2);
  }

  /// Advective flux difference and viscous stress difference across the D-control volume along A.
  template <int A>
  KOKKOS_FORCEINLINE_FUNCTION void along(const int i, const int j, const int k, double& adv, double& diff) const {
    const Field& q = vel<D>();
    double F[2], S[2];
    if (A == D) {
      // Fluxes at the cell centres on either side of the face.
      for (int side = 0; side < 2; ++side) {
        const int o = side - 1;  // cell c = face + o along D
        const double qm1 = at<D>(q, i, j, k, o - 1), q0 = at<D>(q, i, j, k, o), q1 = at<D>(q, i, j, k, o + 1),
                     q2 = at<D>(q, i, j, k, o + 2);
        const double e = at<D>(eps, i, j, k, o);
        const double mass = e * 0.5 * (q0 + q1);
        F[side] = mass * fluid::muscl_interface(limiter, qm1, q0, q1, q2, mass);
        S[side] = e * 2 * nu * (q1 - q0) * inv_h[D];
      }
    } else {
      const Field& w = vel<A>();
      for (int side = 0; side < 2; ++side) {
        const int o = side;  // edge at face + o along A
        const double e = 0.25 * (at<A>(eps, i, j, k, o) + at2<A, D>(eps, i, j, k, o, -1) +
                                 at<A>(eps, i, j, k, o - 1) + at2<A, D>(eps, i, j, k, o - 1, -1));
        const double wa = at<A>(w, i, j, k, o), wb = at2<A, D>(w, i, j, k, o, -1);
        const double mass = e * 0.5 * (wa + wb);
        const double qm1 = at<A>(q, i, j, k, o - 2), q0 = at<A>(q, i, j, k, o - 1), q1 = at<A>(q, i, j, k, o),
                     q2 = at<A>(q, i, j, k, o + 1);
        F[side] = mass * fluid::muscl_interface(limiter, qm1, q0, q1, q2, mass);
        S[side] = e * nu * ((q1 - q0) * inv_h[A] + (wa - wb) * inv_h[D]);
      }
    }
    adv += (F[1] - F[0]) * inv_h[A];
    diff += (S[1] - S[0]) * inv_h[A];
  }

  KOKKOS_INLINE_FUNCTION void operator()(const int i, const int j, const int k) const {
    double adv = 0, diff = 0;
    along<0>(i, j, k, adv, diff);
    along<1>(i, j, k, adv, diff);
    along<2>(i, j, k, adv, diff);
    const double eps_face = 0.5 * (eps(i, j, k) + at<D>(eps, i, j, k, -1));
    out(i, j, k) = -adv + diff + eps_face * body + src(i, j, k) * inv_rho;
  }
};

template <int D, class Space, class Field>
void launch_momentum_rhs(const Space& space, const std::array<Field, 3>& vel, const Field& eps, const Field& src,
                         const Field& out, const std::array<double, 3>& h, double nu, double body, double inv_rho,
                         fluid::Limiter limiter, const std::array<int, 3>& lo, const std::array<int, 3>& hi) {
  MomentumRhs<D, Field> f;
  f.u0 = vel[0];
  f.u1 = vel[1];
  f.u2 = vel[2];
  f.eps = eps;
  f.src = src;
  f.out = out;
  for (int a = 0; a < 3; ++a) f.inv_h[a] = 1.0 / h[a];
  f.nu = nu;
  f.body = body;
  f.inv_rho = inv_rho;
  f.limiter = limiter;
  Kokkos::parallel_for("shoal::cfd::momentum_rhs",
                       Kokkos::MDRangePolicy<Space, Kokkos::Rank<3>>(space, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
                       f);
}

}  // namespace

template <class ExecSpace>
FluidSolver<ExecSpace>::FluidSolver(ExecSpace space, const Grid& grid, const FluidSettings& settings)
    : space_(space), grid_(grid), settings_(settings) {
  grid_.validate();
  if (!(settings_.density > 0) || !(settings_.viscosity >= 0))
    throw std::invalid_argument("shoal::cfd: fluid density must be positive and viscosity non-negative");
  const int e0 = grid_.n[0] + 2 * G + 1, e1 = grid_.n[1] + 2 * G + 1, e2 = grid_.n[2] + 2 * G + 1;
  const char* names = "uvw";
  for (int d = 0; d < 3; ++d) {
    const std::string c(1, names[d]);
    vel_[d] = Field("shoal::cfd::" + c, e0, e1, e2);
    vel_old_[d] = Field("shoal::cfd::" + c + "_old", e0, e1, e2);
    rhs_[d] = Field("shoal::cfd::" + c + "_rhs", e0, e1, e2);
    src_[d] = Field("shoal::cfd::" + c + "_source", e0, e1, e2);
  }
  eps_ = Field("shoal::cfd::eps", e0, e1, e2);
  eps_next_ = Field("shoal::cfd::eps_next", e0, e1, e2);
  Kokkos::deep_copy(space_, eps_, 1.0);
  Kokkos::deep_copy(space_, eps_next_, 1.0);
  pressure_ = Field("shoal::cfd::p", grid_.n[0], grid_.n[1], grid_.n[2]);
  pressure_rhs_ = Field("shoal::cfd::p_rhs", grid_.n[0], grid_.n[1], grid_.n[2]);
  poisson_ = std::make_unique<PoissonSolver<ExecSpace>>(
      space_, grid_.n, grid_.h, std::array<bool, 3>{grid_.periodic(0), grid_.periodic(1), grid_.periodic(2)},
      settings_.poisson);
  update_pressure_coefficients();
  fill_ghosts();
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::enable_drag() {
  if (drag_enabled_) return;
  const int e0 = grid_.n[0] + 2 * G + 1, e1 = grid_.n[1] + 2 * G + 1, e2 = grid_.n[2] + 2 * G + 1;
  const char* names = "uvw";
  for (int d = 0; d < 3; ++d) {
    drag_beta_[d] = Field(std::string("shoal::cfd::drag_beta_") + names[d], e0, e1, e2);
    drag_beta_v_[d] = Field(std::string("shoal::cfd::drag_beta_v_") + names[d], e0, e1, e2);
    vel_stage1_[d] = Field(std::string("shoal::cfd::stage1_") + names[d], e0, e1, e2);
    exchange_[d] = Field(std::string("shoal::cfd::exchange_") + names[d], e0, e1, e2);
  }
  pressure_stage1_ = Field("shoal::cfd::p_stage1", grid_.n[0], grid_.n[1], grid_.n[2]);
  pressure_mean_ = Field("shoal::cfd::p_mean", grid_.n[0], grid_.n[1], grid_.n[2]);
  drag_enabled_ = true;
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::active_range(int axis, std::array<int, 3>& lo, std::array<int, 3>& hi) const {
  for (int a = 0; a < 3; ++a) {
    lo[a] = G;
    hi[a] = G + grid_.n[a];  // exclusive
  }
  const FaceKind klo = grid_.bc[2 * axis].kind, khi = grid_.bc[2 * axis + 1].kind;
  if (klo != FaceKind::periodic && klo != FaceKind::outlet) lo[axis] = G + 1;
  if (khi == FaceKind::outlet) hi[axis] = G + grid_.n[axis] + 1;
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::fill_ghosts(const Field& f, int component) const {
  for (int a = 0; a < 3; ++a) {
    const int n = grid_.n[a];
    const int ext_s = int(f.extent(a == 0 ? 1 : 0)), ext_t = int(f.extent(a == 2 ? 1 : 2));
    for (int side = 0; side < 2; ++side) {
      const FaceBC bc = grid_.bc[2 * a + side];
      const int kind = int(bc.kind);
      const bool normal = component == a;
      const bool scalar = component == 3;
      double value = 0;  // boundary value of this component
      if (!scalar) {
        if (normal) value = bc.kind == FaceKind::inflow ? bc.velocity[a] : 0.0;
        else value = (bc.kind == FaceKind::wall || bc.kind == FaceKind::inflow) ? bc.velocity[component] : 0.0;
      }
      if (bc.kind == FaceKind::periodic && side == 1) continue;  // both sides done at once
      // An inflow's velocity is superficial (volume flux per area): the face carries U / eps of
      // the cell behind it, so a bed at the inlet receives the flux U, not eps U.
      const bool superficial = !scalar && normal && bc.kind == FaceKind::inflow;
      const Field eps = eps_next_;
      const int cell = side == 0 ? G : G + n - 1;
      Kokkos::parallel_for(
          "shoal::cfd::fill_ghosts",
          Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<2>>(space_, {0, 0}, {ext_s, ext_t}),
          KOKKOS_LAMBDA(const int s, const int t) {
            auto ref = [&](int m) -> double& {
              return a == 0 ? f(m, s, t) : (a == 1 ? f(s, m, t) : f(s, t, m));
            };
            if (kind == int(FaceKind::periodic)) {
              for (int m = 1; m <= G; ++m) ref(G - m) = ref(G + n - m);
              for (int m = 0; m <= G; ++m) ref(G + n + m) = ref(G + m);
              return;
            }
            const bool outlet = kind == int(FaceKind::outlet);
            const bool mirror_odd = kind == int(FaceKind::wall) || kind == int(FaceKind::inflow);
            if (scalar || (!normal && outlet)) {  // zero gradient
              if (side == 0)
                for (int m = 1; m <= G; ++m) ref(G - m) = ref(G);
              else
                for (int m = 0; m <= G; ++m) ref(G + n + m) = ref(G + n - 1);
              return;
            }
            if (normal) {
              if (outlet) {
                if (side == 0)
                  for (int m = 1; m <= G; ++m) ref(G - m) = ref(G);
                else
                  for (int m = 1; m <= G; ++m) ref(G + n + m) = ref(G + n);
                return;
              }
              double face = value;
              if (superficial) {
                const int sc = s < int(eps.extent(a == 0 ? 1 : 0)) ? s : 0;
                const int tc = t < int(eps.extent(a == 2 ? 1 : 2)) ? t : 0;
                face /= a == 0 ? eps(cell, sc, tc) : (a == 1 ? eps(sc, cell, tc) : eps(sc, tc, cell));
              }
              if (side == 0) {
                ref(G) = face;
                for (int m = 1; m <= G; ++m) ref(G - m) = 2 * face - ref(G + m);
              } else {
                ref(G + n) = face;
                for (int m = 1; m <= G; ++m) ref(G + n + m) = 2 * face - ref(G + n - m);
              }
              return;
            }
            // tangential component on a wall / inflow (odd mirror about the wall value) or slip (even)
            if (side == 0) {
              for (int m = 0; m < G; ++m)
                ref(G - 1 - m) = mirror_odd ? 2 * value - ref(G + m) : ref(G + m);
            } else {
              for (int m = 0; m <= G; ++m) {
                const int src = G + n - 1 - m < G ? G : G + n - 1 - m;
                ref(G + n + m) = mirror_odd ? 2 * value - ref(src) : ref(src);
              }
            }
          });
    }
  }
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::fill_ghosts() {
  for (int d = 0; d < 3; ++d) fill_ghosts(vel_[d], d);
  fill_ghosts(eps_, 3);
  fill_ghosts(eps_next_, 3);
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::set_velocity(const std::function<double(int, double, double, double)>& u) {
  for (int d = 0; d < 3; ++d) {
    auto h = Kokkos::create_mirror_view(vel_[d]);
    Kokkos::deep_copy(h, 0.0);
    for (int i = G; i <= G + grid_.n[0]; ++i)
      for (int j = G; j <= G + grid_.n[1]; ++j)
        for (int k = G; k <= G + grid_.n[2]; ++k) {
          const int idx[3] = {i - G, j - G, k - G};
          double x[3];
          for (int a = 0; a < 3; ++a) x[a] = grid_.lo[a] + (idx[a] + (a == d ? 0.0 : 0.5)) * grid_.h[a];
          h(i, j, k) = u(d, x[0], x[1], x[2]);
        }
    Kokkos::deep_copy(vel_[d], h);
  }
  fill_ghosts();
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::set_volume_fraction(const std::function<double(double, double, double)>& eps) {
  auto h = Kokkos::create_mirror_view(eps_);
  Kokkos::deep_copy(h, 1.0);
  for (int i = G; i < G + grid_.n[0]; ++i)
    for (int j = G; j < G + grid_.n[1]; ++j)
      for (int k = G; k < G + grid_.n[2]; ++k)
        h(i, j, k) = eps(grid_.lo[0] + (i - G + 0.5) * grid_.h[0], grid_.lo[1] + (j - G + 0.5) * grid_.h[1],
                         grid_.lo[2] + (k - G + 0.5) * grid_.h[2]);
  Kokkos::deep_copy(eps_, h);
  Kokkos::deep_copy(eps_next_, h);
  fill_ghosts();
  update_pressure_coefficients();
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::update_pressure_coefficients(double dt, double drag_weight) {
  // beta / h^2 = eps_face / (rho h^2) on interior and periodic faces; at a wall,
  // slip or inflow face 0 (Neumann: the normal velocity is given); at an outlet
  // 2 eps / (rho h^2) (p' = 0 half a cell away). With implicit drag the pressure
  // gradient moves the face velocity by eps/(eps + c dt beta/rho) of the drag-free
  // amount, so the coefficient is eps^2 / ((eps + c dt beta/rho) rho h^2).
  const Field eps = eps_next_;
  const double inv_rho = 1.0 / settings_.density;
  const bool drag = drag_enabled_ && drag_weight > 0;
  const double cdt = drag_weight * dt * inv_rho;
  for (int a = 0; a < 3; ++a) {
    Field b = poisson_->coefficient(a);
    const Field beta = drag ? drag_beta_[a] : Field();
    const int n = grid_.n[a];
    const double scale = inv_rho / (grid_.h[a] * grid_.h[a]);
    const int klo = int(grid_.bc[2 * a].kind), khi = int(grid_.bc[2 * a + 1].kind);
    Kokkos::parallel_for(
        "shoal::cfd::pressure_coefficients",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(
            space_, {0, 0, 0}, {int(b.extent(0)), int(b.extent(1)), int(b.extent(2))}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          const int f = a == 0 ? i : (a == 1 ? j : k);
          const int ci = i + G, cj = j + G, ck = k + G;
          const double e_hi = eps(ci, cj, ck);
          const double e_lo = shifted(eps, ci, cj, ck, a, -1);
          // Ghost cells hold the periodic images, so a wrap face averages like an interior one.
          double e_face = 0.5 * (e_hi + e_lo), factor = 1;
          if (f == 0 && klo != int(FaceKind::periodic)) {
            e_face = klo == int(FaceKind::outlet) ? e_hi : 0.0;
            factor = 2;
          } else if (f == n && khi != int(FaceKind::periodic)) {
            e_face = khi == int(FaceKind::outlet) ? e_lo : 0.0;
            factor = 2;
          }
          double value = factor * e_face * scale;
          if (drag && value > 0) value *= e_face / (e_face + cdt * beta(ci, cj, ck));
          b(i, j, k) = value;
        });
  }
  poisson_->update_coefficients();
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::momentum_rhs(int axis, const Field& eps, const Field& out) const {
  std::array<int, 3> lo, hi;
  active_range(axis, lo, hi);
  const double nu = settings_.viscosity / settings_.density, inv_rho = 1.0 / settings_.density;
  const double body = settings_.body_acceleration[axis];
  if (axis == 0)
    launch_momentum_rhs<0>(space_, vel_, eps, src_[0], out, grid_.h, nu, body, inv_rho, settings_.limiter, lo, hi);
  else if (axis == 1)
    launch_momentum_rhs<1>(space_, vel_, eps, src_[1], out, grid_.h, nu, body, inv_rho, settings_.limiter, lo, hi);
  else
    launch_momentum_rhs<2>(space_, vel_, eps, src_[2], out, grid_.h, nu, body, inv_rho, settings_.limiter, lo, hi);
}

template <class ExecSpace>
PoissonResult FluidSolver<ExecSpace>::project(double dt_stage, double dt_step, double drag_weight) {
  // A p' = -(div(eps u*) + (eps_next - eps)/dt) / dt_stage, then u -= dt_stage/rho grad p'.
  const Field u = vel_[0], v = vel_[1], w = vel_[2], eps = eps_, epsn = eps_next_, rhs = pressure_rhs_;
  const double ih0 = 1 / grid_.h[0], ih1 = 1 / grid_.h[1], ih2 = 1 / grid_.h[2];
  const double inv_stage = 1 / dt_stage, inv_step = eps_rate_ / dt_step;
  Kokkos::parallel_for(
      "shoal::cfd::divergence",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {grid_.n[0], grid_.n[1], grid_.n[2]}),
      KOKKOS_LAMBDA(const int i0, const int j0, const int k0) {
        const int i = i0 + G, j = j0 + G, k = k0 + G;
        const double e = epsn(i, j, k);
        const double div = flux_divergence(u, v, w, epsn, i, j, k, ih0, ih1, ih2);
        rhs(i0, j0, k0) = -(div + (e - eps(i, j, k)) * inv_step) * inv_stage;
      });
  const PoissonResult res = poisson_->solve(pressure_, pressure_rhs_);
  const Field p = pressure_;
  const double inv_rho = 1 / settings_.density;
  for (int a = 0; a < 3; ++a) {
    std::array<int, 3> lo, hi;
    active_range(a, lo, hi);
    const Field q = vel_[a];
    const int n = grid_.n[a];
    const double coef = dt_stage * inv_rho / grid_.h[a];
    const bool periodic = grid_.periodic(a);
    const bool drag = drag_enabled_ && drag_weight > 0;
    const Field beta = drag ? drag_beta_[a] : Field();
    const Field epsn_face = eps_next_;
    const double cdt = drag_weight * dt_step * inv_rho;
    Kokkos::parallel_for(
        "shoal::cfd::correct_velocity",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          const double dp = face_pressure_difference(p, i, j, k, a, n, periodic);
          double damping = 1;
          if (drag) {
            const double e = 0.5 * (epsn_face(i, j, k) + shifted(epsn_face, i, j, k, a, -1));
            damping = e / (e + cdt * beta(i, j, k));
          }
          q(i, j, k) -= coef * damping * dp;
        });
  }
  fill_ghosts();
  return res;
}

template <class ExecSpace>
FluidStepInfo FluidSolver<ExecSpace>::step(double dt) {
  if (!(dt > 0)) throw std::invalid_argument("shoal::cfd: fluid time step must be positive");
  FluidStepInfo info;
  info.dt = dt;
  fill_ghosts(eps_next_, 3);
  if (!drag_enabled_) update_pressure_coefficients();
  for (int d = 0; d < 3; ++d) Kokkos::deep_copy(space_, vel_old_[d], vel_[d]);
  for (int stage = 0; stage < 2; ++stage) {
    // Implicit drag: weight 1 in the first stage, 1/2 in the second (Heun's average).
    const double drag_weight = drag_enabled_ ? (stage == 0 ? 1.0 : 0.5) : 0.0;
    if (drag_enabled_) update_pressure_coefficients(dt, drag_weight);
    const Field eps_rhs = stage == 0 ? eps_ : eps_next_;
    for (int d = 0; d < 3; ++d) momentum_rhs(d, eps_rhs, rhs_[d]);
    if (drag_enabled_) {  // Heun: each stage's explicit forces count half (boundary_impulse())
      for (int d = 0; d < 3; ++d) {
        std::array<int, 3> lo, hi;
        active_range(d, lo, hi);
        const Field r = rhs_[d];
        double sum = 0;
        Kokkos::parallel_reduce(
            "shoal::cfd::explicit_force_sum",
            Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
            KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) { acc += r(i, j, k); }, sum);
        boundary_impulse_[std::size_t(d)] += 0.5 * dt * settings_.density * grid_.cell_volume() * sum;
      }
    }
    for (int d = 0; d < 3; ++d) {
      std::array<int, 3> lo, hi;
      active_range(d, lo, hi);
      const Field q = vel_[d], q0 = vel_old_[d], r = rhs_[d], e0 = eps_, e1 = eps_next_;
      const int s = stage;
      const bool drag = drag_weight > 0;
      const Field beta = drag ? drag_beta_[d] : Field(), beta_v = drag ? drag_beta_v_[d] : Field();
      const double cdt = drag_weight * dt / settings_.density;
      Kokkos::parallel_for(
          "shoal::cfd::advance_momentum",
          Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
          KOKKOS_LAMBDA(const int i, const int j, const int k) {
            const double f_old = 0.5 * (e0(i, j, k) + shifted(e0, i, j, k, d, -1));
            const double f_new = 0.5 * (e1(i, j, k) + shifted(e1, i, j, k, d, -1));
            const double m = s == 0 ? f_old * q0(i, j, k) + dt * r(i, j, k)
                                    : 0.5 * f_old * q0(i, j, k) + 0.5 * (f_new * q(i, j, k) + dt * r(i, j, k));
            if (drag)
              q(i, j, k) = (m + cdt * beta_v(i, j, k)) / (f_new + cdt * beta(i, j, k));
            else
              q(i, j, k) = m / f_new;
          });
    }
    for (int d = 0; d < 3; ++d) fill_ghosts(vel_[d], d);
    const PoissonResult res = project(stage == 0 ? dt : 0.5 * dt, dt, drag_weight);
    info.pressure_iterations += res.iterations;
    info.pressure_residual = res.relative_residual;
    info.converged = info.converged && res.converged;
    if (drag_enabled_ && stage == 0) {
      Kokkos::deep_copy(space_, pressure_stage1_, pressure_);
      for (int d = 0; d < 3; ++d) Kokkos::deep_copy(space_, vel_stage1_[d], vel_[d]);
    }
  }
  if (drag_enabled_) {
    const Field p1 = pressure_stage1_, p2 = pressure_, pm = pressure_mean_;
    Kokkos::parallel_for(
        "shoal::cfd::step_mean_pressure",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {0, 0, 0}, {grid_.n[0], grid_.n[1], grid_.n[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) { pm(i, j, k) = 0.5 * (p1(i, j, k) + p2(i, j, k)); });
    accumulate_exchange(dt);
    // The pressure's total push on the fluid, -dt sum grad p_mean V over the velocity faces: a sum
    // that telescopes to the pressure on the boundary (the interphase part is in the exchange).
    for (int a = 0; a < 3; ++a) {
      std::array<int, 3> lo, hi;
      active_range(a, lo, hi);
      const Field p = pressure_mean_;
      const int n = grid_.n[a];
      const bool periodic = grid_.periodic(a);
      double sum = 0;
      Kokkos::parallel_reduce(
          "shoal::cfd::pressure_force_sum",
          Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
          KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
            const double dp = face_pressure_difference(p, i, j, k, a, n, periodic);
            acc += dp;
          },
          sum);
      boundary_impulse_[std::size_t(a)] -= dt * grid_.cell_volume() / grid_.h[a] * sum;
    }
  }
  info.continuity_residual = continuity_residual(dt / eps_rate_);
  eps_rate_ = 1;
  Kokkos::deep_copy(space_, eps_, eps_next_);
  time_ += dt;
  ++steps_;
  return info;
}


template <class ExecSpace>
void FluidSolver<ExecSpace>::save_state(io::Checkpoint& c) const {
  c.set("fluid.time", time_);
  c.set_int("fluid.steps", steps_);
  const char* names = "uvw";
  for (int d = 0; d < 3; ++d) c.reals[std::string("fluid.") + names[d]] = io::flat_reals(vel_[d]);
  c.reals["fluid.eps"] = io::flat_reals(eps_);
  c.reals["fluid.eps_next"] = io::flat_reals(eps_next_);
  c.reals["fluid.pressure"] = io::flat_reals(pressure_);
  c.reals["fluid.boundary_impulse"] = {boundary_impulse_[0], boundary_impulse_[1], boundary_impulse_[2]};
  if (drag_enabled_) {
    c.reals["fluid.pressure_mean"] = io::flat_reals(pressure_mean_);
    for (int d = 0; d < 3; ++d) c.reals[std::string("fluid.exchange_") + names[d]] = io::flat_reals(exchange_[d]);
  }
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::restore_state(const io::Checkpoint& c) {
  time_ = c.real("fluid.time");
  steps_ = c.integer("fluid.steps");
  const char* names = "uvw";
  for (int d = 0; d < 3; ++d) {
    const std::string key = std::string("fluid.") + names[d];
    io::fill_from(vel_[d], c.array(key), key);
  }
  io::fill_from(eps_, c.array("fluid.eps"), "fluid.eps");
  io::fill_from(eps_next_, c.array("fluid.eps_next"), "fluid.eps_next");
  io::fill_from(pressure_, c.array("fluid.pressure"), "fluid.pressure");
  const auto& b = c.array("fluid.boundary_impulse");
  boundary_impulse_ = {b.at(0), b.at(1), b.at(2)};
  if (c.has("fluid.pressure_mean")) {
    enable_drag();
    io::fill_from(pressure_mean_, c.array("fluid.pressure_mean"), "fluid.pressure_mean");
    for (int d = 0; d < 3; ++d) {
      const std::string key = std::string("fluid.exchange_") + names[d];
      io::fill_from(exchange_[d], c.array(key), key);
    }
  }
  fill_ghosts();
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::clear_exchange() {
  if (!drag_enabled_) return;
  for (int d = 0; d < 3; ++d) Kokkos::deep_copy(space_, exchange_[d], 0.0);
}

template <class ExecSpace>
void FluidSolver<ExecSpace>::accumulate_exchange(double dt) {
  const Field p = pressure_mean_, epsn = eps_next_;
  const double volume = grid_.cell_volume();
  for (int a = 0; a < 3; ++a) {
    std::array<int, 3> lo, hi;
    active_range(a, lo, hi);
    const Field beta = drag_beta_[a], beta_v = drag_beta_v_[a], q1 = vel_stage1_[a], q2 = vel_[a], out = exchange_[a];
    const int n = grid_.n[a];
    const bool periodic = grid_.periodic(a);
    const double ih = 1 / grid_.h[a];
    Kokkos::parallel_for(
        "shoal::cfd::accumulate_exchange",
        Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}),
        KOKKOS_LAMBDA(const int i, const int j, const int k) {
          // grad p_mean at the face, as the projection takes it
          const double dp = face_pressure_difference(p, i, j, k, a, n, periodic);
          const double e = 0.5 * (epsn(i, j, k) + shifted(epsn, i, j, k, a, -1));
          const double drag = 0.5 * dt * (2 * beta_v(i, j, k) - beta(i, j, k) * (q1(i, j, k) + q2(i, j, k)));
          // The grains' pressure force sums to (1 - eps_face) grad p over faces, half of it on a
          // boundary face (only one cell beside it).
          const int f = (a == 0 ? i : (a == 1 ? j : k)) - G;
          const double share = (!periodic && (f == 0 || f == n)) ? 0.5 : 1.0;
          out(i, j, k) += volume * (drag + share * dt * (1 - e) * dp * ih);
        });
    // An inflow face carries no velocity of its own, but the grains in the half cell behind it
    // feel the interior gradient carried through it (Coupler::particle_forces) and the drag of
    // the inflow velocity: the reaction of both, as on a boundary face (half a cell).
    for (int side = 0; side < 2; ++side) {
      if (grid_.bc[2 * a + side].kind != FaceKind::inflow || n < 2) continue;
      int flo[3] = {G, G, G}, fhi[3] = {G + grid_.n[0], G + grid_.n[1], G + grid_.n[2]};
      const int face = side == 0 ? G : G + n;
      flo[a] = face;
      fhi[a] = face + 1;
      Kokkos::parallel_for(
          "shoal::cfd::accumulate_exchange_inflow",
          Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {flo[0], flo[1], flo[2]}, {fhi[0], fhi[1], fhi[2]}),
          KOKKOS_LAMBDA(const int i, const int j, const int k) {
            int c0[3] = {i - G, j - G, k - G}, c1[3] = {i - G, j - G, k - G};
            c0[a] = side == 0 ? 0 : n - 1;  // the cell behind the face
            c1[a] = side == 0 ? 1 : n - 2;  // its interior neighbour
            const double g = (side == 0 ? 1.0 : -1.0) * (p(c1[0], c1[1], c1[2]) - p(c0[0], c0[1], c0[2])) * ih;
            const double e = epsn(c0[0] + G, c0[1] + G, c0[2] + G);
            const double drag = beta_v(i, j, k) - beta(i, j, k) * q2(i, j, k);
            out(i, j, k) += volume * 0.5 * dt * ((1 - e) * g + drag);
          });
    }
  }
}

template <class ExecSpace>
double FluidSolver<ExecSpace>::continuity_residual(double dt) const {
  const Field u = vel_[0], v = vel_[1], w = vel_[2], eps = eps_, epsn = eps_next_;
  const double ih0 = 1 / grid_.h[0], ih1 = 1 / grid_.h[1], ih2 = 1 / grid_.h[2], inv_dt = 1 / dt;
  double worst = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::continuity_residual",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {G, G, G},
                                                        {G + grid_.n[0], G + grid_.n[1], G + grid_.n[2]}),
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
        const double e = epsn(i, j, k);
        const double div = flux_divergence(u, v, w, epsn, i, j, k, ih0, ih1, ih2);
        const double r = fabs(div + (e - eps(i, j, k)) * inv_dt);
        if (r > acc) acc = r;
      },
      Kokkos::Max<double>(worst));
  return parallel::grid_world().max(worst);
}

template <class ExecSpace>
double FluidSolver<ExecSpace>::stable_dt() const {
  const Field u = vel_[0], v = vel_[1], w = vel_[2];
  const double ih0 = 1 / grid_.h[0], ih1 = 1 / grid_.h[1], ih2 = 1 / grid_.h[2];
  double rate = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::cfl",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {G, G, G},
                                                        {G + grid_.n[0], G + grid_.n[1], G + grid_.n[2]}),
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
        const double r = max(fabs(u(i, j, k)), fabs(u(i + 1, j, k))) * ih0 +
                         max(fabs(v(i, j, k)), fabs(v(i, j + 1, k))) * ih1 +
                         max(fabs(w(i, j, k)), fabs(w(i, j, k + 1))) * ih2;
        if (r > acc) acc = r;
      },
      Kokkos::Max<double>(rate));
  rate = parallel::grid_world().max(rate);  // the fluid step is every process's
  double dt = settings_.max_dt;
  if (rate > 0) dt = std::min(dt, settings_.cfl / rate);
  const double nu = settings_.viscosity / settings_.density;
  double inv_h2 = 0;
  for (int a = 0; a < 3; ++a)
    if (grid_.n[a] > 1) inv_h2 += 1 / (grid_.h[a] * grid_.h[a]);
  if (nu > 0 && inv_h2 > 0) dt = std::min(dt, settings_.viscous_number / (nu * inv_h2));
  return dt;
}

template <class ExecSpace>
double FluidSolver<ExecSpace>::kinetic_energy() const {
  const Field u = vel_[0], v = vel_[1], w = vel_[2], eps = eps_;
  double sum = 0;
  Kokkos::parallel_reduce(
      "shoal::cfd::kinetic_energy",
      Kokkos::MDRangePolicy<ExecSpace, Kokkos::Rank<3>>(space_, {G, G, G},
                                                        {G + grid_.n[0], G + grid_.n[1], G + grid_.n[2]}),
      KOKKOS_LAMBDA(const int i, const int j, const int k, double& acc) {
        // Face-wise average of u^2 (exact for the discrete energy of a MAC field).
        const double uu = 0.5 * (u(i, j, k) * u(i, j, k) + u(i + 1, j, k) * u(i + 1, j, k));
        const double vv = 0.5 * (v(i, j, k) * v(i, j, k) + v(i, j + 1, k) * v(i, j + 1, k));
        const double ww = 0.5 * (w(i, j, k) * w(i, j, k) + w(i, j, k + 1) * w(i, j, k + 1));
        acc += eps(i, j, k) * (uu + vv + ww);
      },
      sum);
  return 0.5 * settings_.density * parallel::grid_world().sum(sum) * grid_.cell_volume();
}

template <class ExecSpace>
io::GridFrame FluidSolver<ExecSpace>::grid_frame() const {
  io::GridFrame frame;
  frame.time = time_;
  frame.step = steps_;
  frame.cells = grid_.n;
  frame.origin = grid_.lo;
  frame.spacing = grid_.h;
  auto hu = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), vel_[0]);
  auto hv = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), vel_[1]);
  auto hw = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), vel_[2]);
  auto he = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), eps_);
  auto hp = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), pressure_);
  const int n0 = grid_.n[0], n1 = grid_.n[1], n2 = grid_.n[2];
  const std::size_t cells = std::size_t(n0) * n1 * n2;
  io::RealField velocity{"velocity", 3, std::vector<double>(3 * cells)};
  io::RealField pressure{"pressure", 1, std::vector<double>(cells)};
  io::RealField excess{"pressure_excess", 1, std::vector<double>(cells)};
  io::RealField eps{"volume_fraction", 1, std::vector<double>(cells)};
  io::RealField vorticity{"vorticity_magnitude", 1, std::vector<double>(cells)};
  io::RealField dissipation{"viscous_dissipation", 1, std::vector<double>(cells)};
  // Cell-centred velocity, including one ghost ring, for central gradients.
  auto U = [&](int c, int i, int j, int k) {
    if (c == 0) return 0.5 * (hu(i, j, k) + hu(i + 1, j, k));
    if (c == 1) return 0.5 * (hv(i, j, k) + hv(i, j + 1, k));
    return 0.5 * (hw(i, j, k) + hw(i, j, k + 1));
  };
  // Hydrostatic reference: p = 0 at the domain's top along -g.
  const auto& g = settings_.gravity;
  double top = 0;
  for (int a = 0; a < 3; ++a) top += g[a] * (g[a] < 0 ? grid_.lo[a] + grid_.n[a] * grid_.h[a] : grid_.lo[a]);
  const double mu = settings_.viscosity;
  for (int k = 0; k < n2; ++k)
    for (int j = 0; j < n1; ++j)
      for (int i = 0; i < n0; ++i) {
        const std::size_t c = (std::size_t(k) * n1 + j) * n0 + i;
        const int I = i + G, J = j + G, K = k + G;
        double grad[3][3];  // grad[a][b] = d u_a / d x_b
        for (int a = 0; a < 3; ++a) {
          velocity.data[3 * c + a] = U(a, I, J, K);
          grad[a][0] = (U(a, I + 1, J, K) - U(a, I - 1, J, K)) / (2 * grid_.h[0]);
          grad[a][1] = (U(a, I, J + 1, K) - U(a, I, J - 1, K)) / (2 * grid_.h[1]);
          grad[a][2] = (U(a, I, J, K + 1) - U(a, I, J, K - 1)) / (2 * grid_.h[2]);
        }
        const double x[3] = {grid_.lo[0] + (i + 0.5) * grid_.h[0], grid_.lo[1] + (j + 0.5) * grid_.h[1],
                             grid_.lo[2] + (k + 0.5) * grid_.h[2]};
        const double gx = g[0] * x[0] + g[1] * x[1] + g[2] * x[2];
        excess.data[c] = hp(i, j, k);
        pressure.data[c] = hp(i, j, k) + settings_.density * (gx - top);
        eps.data[c] = he(I, J, K);
        const double wx = grad[2][1] - grad[1][2], wy = grad[0][2] - grad[2][0], wz = grad[1][0] - grad[0][1];
        vorticity.data[c] = std::sqrt(wx * wx + wy * wy + wz * wz);
        double dd = 0, div = 0;
        for (int a = 0; a < 3; ++a) {
          div += grad[a][a];
          for (int b = 0; b < 3; ++b) {
            const double s = 0.5 * (grad[a][b] + grad[b][a]);
            dd += s * s;
          }
        }
        dissipation.data[c] = 2 * mu * dd - (2.0 / 3.0) * mu * div * div;
      }
  frame.cell_fields = {velocity, pressure, excess, eps, vorticity, dissipation};
  return frame;
}

#define SHOAL_INSTANTIATE_FLUID(SPACE) template class FluidSolver<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_FLUID)

}  // namespace shoal::cfd
