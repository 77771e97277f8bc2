// CFD-DEM coupling (unresolved, volume-averaged, MFiX "model A"):
//  * deposition: grain volume -> fluid fraction eps = 1 - sum(w V_p)/V_cell, and the
//    grains' drag coefficients -> the fluid's implicit drag on its faces;
//  * interpolation: u_f, eps, grad p at each grain with the same weights
//    (kernels/transfer/weights.hpp), so what a grain receives the fluid gives;
//  * forces on a grain: drag DgA V_p (u_f - v_p) (semi-implicit in the DEM update) and
//    the pressure force -V_p grad p, whose hydrostatic part is the buoyancy.
#pragma once

#include <Kokkos_Core.hpp>
#include <Kokkos_ScatterView.hpp>

#include <array>
#include <utility>

#include "cfd/fluid_solver.hpp"
#include "dem/particle_set.hpp"
#include "kernels/drag/drag_laws.hpp"

namespace shoal::coupling {

struct CouplingSettings {
  drag::DragLaw law{};
  double kernel_width = 1.0;         // transfer kernel half-width in cells (1: trilinear)
  double min_fluid_fraction = 0.25;  // eps is clamped from below (over-packed cells)
  bool two_way = true;               // false: the fluid does not feel the grains' drag
};

template <class ExecSpace>
class Coupler {
 public:
  using memory_space = typename ExecSpace::memory_space;
  using Fluid = cfd::FluidSolver<ExecSpace>;
  using Field = typename Fluid::Field;
  using Particles = dem::ParticleSet<memory_space>;
  using VectorView = Kokkos::View<double* [3], memory_space>;
  using ScalarView = Kokkos::View<double*, memory_space>;

  Coupler(ExecSpace space, const Fluid& fluid, const CouplingSettings& settings);

  /// Writes the fluid's eps_next from the grains at x + lookahead v (the fluid steps first:
  /// its eps_next is the fraction at the end of the step the grains are about to make);
  /// returns the deposited solid volume and counts the cells clamped at min_fluid_fraction.
  double deposit_volume(const Particles& p, Fluid& fluid, double lookahead = 0);
  /// Drag coefficient and pressure force of every grain from the current fluid fields.
  void particle_forces(const Particles& p, const Fluid& fluid, const VectorView& force, const VectorView& fluid_velocity,
                       const ScalarView& drag, const ScalarView& fluid_fraction = ScalarView());
  /// The grains' drag, implicit on the fluid faces (two-way coupling).
  void deposit_drag(const Particles& p, const ScalarView& drag, Fluid& fluid);

  /// Makes the exchange of the last fluid step(s) conserve momentum: the momentum the grains
  /// received (`impulse`) plus the fluid's interphase impulse (Fluid::exchange_impulse) should
  /// cancel; what they leave over in each cell is taken back from both phases there as one
  /// common velocity (so the slip, and with it the drag, is untouched). Clears both impulses.
  /// Returns the total momentum taken back [kg m/s].
  std::array<double, 3> conserve_momentum(const Particles& p, const VectorView& impulse, Fluid& fluid);

  long clamped_cells() const { return clamped_; }
  /// A distributed run: time spent summing the deposits' cells over processes [s] (with the
  /// wait for the slowest process).
  double cell_sums_time() const { return cell_sums_s_; }
  /// Cell-centred deposits of the last deposit_drag(): beta = sum DgA V_p w / V_cell [kg/(m^3 s)]
  /// and beta v_p (so beta_v / beta is the drag-weighted grain velocity of a cell).
  const Field& drag_per_volume() const { return beta_; }
  const Field& drag_velocity(int d) const { return beta_v_[d]; }
  const CouplingSettings& settings() const { return settings_; }

 private:
  ExecSpace space_;
  cfd::Grid grid_;
  CouplingSettings settings_;
  double rho_f_, mu_f_;
  std::array<double, 3> gravity_;
  Field solid_, beta_, beta_v_[3];  // cell-centred deposits (n0 x n1 x n2)
  Field excess_[3], grain_mass_;    // conserve_momentum: momentum left over and grain mass per cell
  long clamped_ = 0;
  double cell_sums_s_ = 0;
  /// The deposit `field` summed over every process (each holds the whole grid), timed.
  void sum_cells(const Field& field);
  // The deposits' ScatterViews, made once per field and reset before each deposit: on CPUs a
  // duplicated ScatterView allocates a copy of its field per thread, which per fluid step
  // would be an allocation and a first touch of every copy (slots: see scatter()).
  using FieldScatter = decltype(Kokkos::Experimental::create_scatter_view(std::declval<Field>()));
  std::array<FieldScatter, 9> scatters_{};
  std::array<const double*, 9> scatter_targets_{};
  /// The ScatterView of `field` in `slot`, reset to zero contributions.
  FieldScatter scatter(int slot, const Field& field);
};

}  // namespace shoal::coupling
