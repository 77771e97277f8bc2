// Volume-averaged incompressible Navier-Stokes for the fluid phase (the study's Sec. II.A):
//   d(eps)/dt + div(eps u) = 0
//   rho [d(eps u)/dt + div(eps u u)] = -eps grad p + div(eps tau) + eps rho g + f_p,
//   tau = mu (grad u + grad u^T),
// on a staggered (MAC) grid. Gravity is carried by the hydrostatic pressure: the
// solver works with the dynamic pressure p' = p - rho g.x, so -eps grad p + eps rho g
// = -eps grad p' exactly and a fluid at rest stays at rest whatever eps is
// (well balanced). Time: Heun's method (SSP-RK2) on eps u, each stage projected
// so that div(eps u) = -(eps^{n+1} - eps^n)/dt holds to the pressure-solver tolerance.
// Advection: conservative, MUSCL-limited second-order upwind; diffusion: central.
#pragma once

#include <Kokkos_Core.hpp>

#include <array>
#include <functional>
#include <limits>
#include <memory>

#include "cfd/grid.hpp"
#include "cfd/poisson.hpp"
#include "io/checkpoint.hpp"
#include "io/hdf5_io.hpp"
#include "kernels/fluid/muscl.hpp"

namespace shoal::cfd {

struct FluidSettings {
  double density = 1000.0;    // rho_f [kg/m^3]
  double viscosity = 1.0e-3;  // mu_f [Pa s]
  std::array<double, 3> gravity{};            // only sets the hydrostatic part of the reported pressure
  std::array<double, 3> body_acceleration{};  // extra uniform forcing [m/s^2], e.g. a mean pressure gradient / rho
  fluid::Limiter limiter = fluid::Limiter::van_leer;
  double cfl = 0.5;             // advective Courant number
  double viscous_number = 0.4;  // dt nu sum(1/h^2) (explicit diffusion; Heun is stable to 0.5)
  double max_dt = std::numeric_limits<double>::infinity();
  PoissonSettings poisson{};
};

struct FluidStepInfo {
  double dt = 0;
  int pressure_iterations = 0;  // both stages
  double pressure_residual = 0;  // last stage, relative
  bool converged = true;
  double continuity_residual = 0;  // max |div(eps u) + d eps/dt| after the step [1/s]
};

template <class ExecSpace>
class FluidSolver {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using device_type = Kokkos::Device<ExecSpace, memory_space>;
  using Field = Kokkos::View<double***, Kokkos::LayoutRight, device_type>;

  FluidSolver(ExecSpace space, const Grid& grid, const FluidSettings& settings);

  const Grid& grid() const { return grid_; }
  const FluidSettings& settings() const { return settings_; }

  /// Ghosted staggered arrays, extents n + 2 ghost + 1 per axis; cell i of the grid is index
  /// i + ghost, face i of axis d likewise. Call fill_ghosts() after writing them.
  Field velocity(int axis) const { return vel_[axis]; }
  /// eps at t^n (current) and at t^{n+1} (to be written by the coupling before step();
  /// left alone it equals the current field). Ghosted, cell-centred.
  Field volume_fraction() const { return eps_; }
  Field volume_fraction_next() const { return eps_next_; }
  /// Momentum source from particles on velocity faces [N/m^3], ghosted like velocity().
  Field momentum_source(int axis) const { return src_[axis]; }
  /// Dynamic pressure p - rho g.x [Pa] (up to a constant when no face is an outlet), cells only.
  Field dynamic_pressure() const { return pressure_; }

  /// Drag from grains, treated implicitly on the fluid side (as MFiX does): on the faces of
  /// component d, the exchange coefficient beta [kg/(m^3 s)] and beta times the grains' velocity,
  /// so the fluid feels beta (v_p - u) with u at the new time. Allocated by enable_drag();
  /// written by the coupling before each step. Stable for any beta dt / rho.
  void enable_drag();
  bool drag_enabled() const { return drag_enabled_; }
  Field drag_coefficient(int axis) const { return drag_beta_[axis]; }
  Field drag_target(int axis) const { return drag_beta_v_[axis]; }

  /// The next step's d(eps)/dt is taken as r (eps^{n+1} - eps^n)/dt (the coupling observes the
  /// grains' change over the last step and applies it, at the same rate, over a step of another
  /// length: r = dt_last... see CoupledSystem). Reset to 1 after the step.
  void set_volume_fraction_rate_factor(double r) { eps_rate_ = r; }

  /// Coupled runs (after enable_drag()): the step-mean dynamic pressure (p1 + p2)/2 of the two
  /// Heun stages, which is the pressure whose gradient moved the fluid over the step, and the
  /// fluid's interphase impulse on each velocity face accumulated since clear_exchange() [kg m/s]:
  /// its implicit drag plus the reaction of the grains' share of the pressure force,
  /// V [dt/2 (2 beta v_p - beta (u1 + u2)) + dt (1 - eps_face) grad p_mean].
  Field step_mean_pressure() const { return drag_enabled_ ? pressure_mean_ : pressure_; }
  Field exchange_impulse(int axis) const { return exchange_[axis]; }
  void clear_exchange();
  /// Coupled runs: the fluid's momentum change from everything but the interphase exchange,
  /// accumulated over all steps [kg m/s]: the explicit forces (advection, viscous stress, body
  /// acceleration) summed over the velocity faces and the total pressure push -dt sum grad p V.
  /// In a conservative discretisation both sums telescope to boundary fluxes: the walls' and
  /// open faces' forces on the fluid (zero in a periodic box).
  std::array<double, 3> boundary_impulse() const { return boundary_impulse_; }
  /// The faces that carry a velocity of their own along `axis` (ghosted index range [lo, hi)).
  void active_faces(int axis, std::array<int, 3>& lo, std::array<int, 3>& hi) const { active_range(axis, lo, hi); }

  /// Host-side initialisation helpers  /// Host-side initialisation helpers (not for the time-step path).
  void set_velocity(const std::function<double(int axis, double x, double y, double z)>& u);
  void set_volume_fraction(const std::function<double(double x, double y, double z)>& eps);
  void fill_ghosts();

  /// Largest stable step for the current velocity (CFL and viscous limits).
  double stable_dt() const;
  FluidStepInfo step(double dt);
  double time() const { return time_; }
  void accumulate_exchange(double dt);  // public for CUDA lambdas
  long steps() const { return steps_; }

  /// 1/2 rho sum eps |u|^2 V over the cells [J].
  double kinetic_energy() const;
  /// max |div(eps_next u) + (eps_next - eps)/dt| over cells for the current fields.
  double continuity_residual(double dt) const;

  /// Cell-centred output fields (velocity, pressure total and excess over hydrostatic,
  /// eps, vorticity magnitude, viscous dissipation) for write_grid_frame.
  io::GridFrame grid_frame() const;

  PoissonSolver<ExecSpace>& poisson() { return *poisson_; }

  /// Restart: velocities, eps (now and next), pressures, the pending exchange, time and the
  /// accumulated boundary impulse, under the key prefix "fluid.".
  void save_state(io::Checkpoint& c) const;
  void restore_state(const io::Checkpoint& c);

  // Steps of step(), public only because CUDA forbids extended device lambdas in private
  // member functions; not for callers.
  PoissonResult project(double dt_stage, double dt_step, double drag_weight);
  /// drag_weight c: the stage's implicit drag, denominators eps_face + c dt beta / rho (0: none).
  void update_pressure_coefficients(double dt = 0, double drag_weight = 0);
  void fill_ghosts(const Field& f, int component) const;  // component 3: scalar (eps)

 private:
  void momentum_rhs(int axis, const Field& eps, const Field& out) const;
  void active_range(int axis, std::array<int, 3>& lo, std::array<int, 3>& hi) const;

  ExecSpace space_;
  Grid grid_;
  FluidSettings settings_;
  std::array<Field, 3> vel_, vel_old_, rhs_, src_;
  Field eps_, eps_next_, pressure_, pressure_rhs_;
  bool drag_enabled_ = false;
  std::array<Field, 3> drag_beta_, drag_beta_v_;
  std::array<Field, 3> vel_stage1_, exchange_;
  Field pressure_stage1_, pressure_mean_;
  double eps_rate_ = 1;
  std::array<double, 3> boundary_impulse_{};
  std::unique_ptr<PoissonSolver<ExecSpace>> poisson_;
  double time_ = 0;
  long steps_ = 0;
};

}  // namespace shoal::cfd
