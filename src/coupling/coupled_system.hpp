// The CFD-DEM time loop of one scene: a fluid step of CFL-limited size, then the
// DEM substeps inside it with the fluid fields frozen (drag semi-implicit on the
// grains, implicit on the fluid). `shoal run` and the verification tests drive the
// same object, so what the tests verify is what the runs do.
#pragma once

#include <Kokkos_Core.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "cfd/fluid_solver.hpp"
#include "core/scene.hpp"
#include "coupling/coupler.hpp"
#include "dem/dem_system.hpp"

namespace shoal::coupling {

/// Grid, fluid settings and coupling settings of a scene with [fluid].
cfd::Grid fluid_grid(const core::Scene& scene);
cfd::FluidSettings fluid_settings(const core::Scene& scene);
CouplingSettings coupling_settings(const core::Scene& scene);

/// Fluid state at a point (cell-centred fields interpolated trilinearly).
struct ProbeSample {
  double pressure = 0;         // total p [Pa]
  double excess_pressure = 0;  // p - p_hydrostatic [Pa] (the dynamic pressure p')
  double fluid_fraction = 0;   // eps
  std::array<double, 3> velocity{};
  std::array<double, 3> excess_pressure_gradient{};  // grad p' of the interpolant [Pa/m]
  std::array<double, 3> solid_velocity{};            // drag-weighted grain velocity [m/s] (0: no grains)
  double drag_per_volume = 0;                        // beta [kg/(m^3 s)]
  /// Local permeability [m^2] from the Darcy flux q = eps (u_f - u_s): k = -mu (q . grad p') / |grad p'|^2
  /// (NaN where |grad p'| < 1e-4 rho_f g or no grains drag); and the drag law's own, k = mu eps^2 / beta.
  double permeability_darcy = 0, permeability_drag = 0;
};

/// The lubrication significance test of Carrara et al. (2019) as the study uses it, over every
/// grain at every sample: X = A v_rel / U_T, Y = v_f / (2 alpha U_T), lubrication significant
/// where log10 X > 0, log10 Y > 0 and log10 X / log10 Y > 1. Here A = 1 (lengths in grain
/// diameters), v_rel = |u_f - v_p|, v_f = |u_f| at the grain, alpha = eps^4.14 (the hindrance
/// of the slip, Richardson-Zaki / Syamlal-O'Brien at Re -> 0), U_T the drag law's terminal
/// velocity of the mean grain.
struct LubricationStats {
  static constexpr int bins = 240;  // log10 X histogram over [-10, 2)
  static constexpr double lo = -10, hi = 2;
  std::vector<double> histogram = std::vector<double>(bins, 0.0);
  double max_log10_x = -1e300, max_log10_y = -1e300;
  double samples = 0, significant = 0;
  double terminal_velocity = 0;
  double percentile_log10_x(double q) const;
};

/// Cost and solver statistics of the coupled loop so far.
struct CouplingStats {
  std::int64_t fluid_steps = 0, dem_substeps = 0, pressure_iterations = 0;
  double fluid_s = 0, coupling_s = 0;   // wall time in the fluid step, in deposition/interpolation
  double max_continuity = 0;            // largest continuity residual after a fluid step [1/s]
  std::array<double, 3> momentum_returned{};  // sum of what close_exchange() took back [kg m/s]
  double last_fluid_dt = 0;
  std::int64_t particle_limited_steps = 0;    // fluid steps shortened by coupling.particle_cfl
  std::int64_t relaxation_limited_steps = 0;  // ... by coupling.relaxation_cfl
};

template <class ExecSpace>
class CoupledSystem {
 public:
  using Fluid = cfd::FluidSolver<ExecSpace>;

  /// The fluid starts at rest with eps from the grains; the grains' first forces include
  /// buoyancy and the pressure force.
  CoupledSystem(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, ExecSpace space = ExecSpace());

  /// One DEM step; first a fluid step when the substeps of the previous one are used up.
  /// `steps_left` (DEM steps to the end of the run) keeps the last fluid step from overshooting.
  void step(std::int64_t steps_left = std::numeric_limits<std::int64_t>::max());

  /// Samples the fluid at points (a kernel; only the samples cross to the host).
  std::vector<ProbeSample> sample(const std::vector<std::array<double, 3>>& points) const;

  Fluid& fluid() { return *fluid_; }
  const Fluid& fluid() const { return *fluid_; }
  Coupler<ExecSpace>& coupler() { return *coupler_; }
  const Coupler<ExecSpace>& coupler() const { return *coupler_; }
  dem::DemSystem<ExecSpace>& dem() { return dem_; }
  const CouplingStats& stats() const { return stats_; }
  /// Total momentum of the fluid, sum rho eps u V over faces [kg m/s].
  std::array<double, 3> fluid_momentum() const;
  /// Grains + fluid momentum [kg m/s], with the exchange settled first (close_exchange()).
  std::array<double, 3> total_momentum();
  /// coupling.conserve_momentum: hands the momentum the exchange has left over so far back
  /// (Coupler::conserve_momentum); done at the start of every fluid step.
  void close_exchange();
  /// Restart: the fluid, the loop's counters and statistics ("coupled." keys); the grains are
  /// the DemSystem's to save. restore_state() on a system built from the checkpoint's grains
  /// (after DemSystem::restore_state()).
  void save_state(io::Checkpoint& c) const;
  void restore_state(const io::Checkpoint& c);

  /// Adds the current grains to the lubrication statistics (a kernel; a histogram comes back).
  void sample_lubrication();
  const LubricationStats& lubrication() const { return lubrication_; }

 private:
  void fluid_step(std::int64_t steps_left);

  ExecSpace space_;
  core::Scene scene_;
  dem::DemSystem<ExecSpace>& dem_;
  std::unique_ptr<Fluid> fluid_;
  std::unique_ptr<Coupler<ExecSpace>> coupler_;
  std::int64_t steps_to_fluid_ = 0;
  CouplingStats stats_;
  LubricationStats lubrication_;
  Kokkos::View<double* [3], typename ExecSpace::memory_space> previous_force_;
};

}  // namespace shoal::coupling
