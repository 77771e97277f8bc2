// Plane shear cell ([shear_cell] in the scene): the bottom wall's grains are fixed, the top
// wall's grains form a rigid plate held at a pressure P by a servo and driven along the flow
// axis at U = I H sqrt(P/rho_s)/d (or U = I_v H P/mu_f). After a compression stage the plate
// moves; from the steady shear strain on, the sheared core (slabs away from both walls) is
// coarse-grained at every log row and averaged: inertial/viscous number, friction tau/P,
// packing fraction; the walls give a second friction, F_flow/F_gradient on the plate.
#pragma once

#include <nlohmann/json.hpp>

#include "analysis/coarse_grain.hpp"
#include "core/scene.hpp"
#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

template <class ExecSpace>
class ShearCell final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  /// Assigns the wall groups (not on a restart: the checkpoint holds them).
  ShearCell(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, bool restart);
  /// Before each step: starts the drive once the compression stage is over.
  void before_step(Sim& sim) override;
  /// At log rows: strain, and the core averages once steady.
  void after_log(Sim& sim, const LogRow& row) override;
  nlohmann::json summary() const;
  /// "shear_cell.state", "shear_cell.plate".
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "shear_cell", and its inertial_number, viscous_number, friction_mu, packing_fraction.
  void summary(nlohmann::json& j, Sim& sim) override;

  // Public only because CUDA forbids extended device lambdas in private member functions.
  /// Gap between the walls: mean plate-grain minus mean fixed-grain coordinate [m]; sets the
  /// lower and upper edges of the sheared core.
  double gap(dem::DemSystem<ExecSpace>& dem, double& bottom_top, double& plate_bottom);
  /// Affine liquid: the fluid velocity at each grain, speed_ (y - bottom)/(top - bottom) along
  /// the flow axis between the walls' grain surfaces (0 below, speed_ above).
  void set_affine_fluid(dem::DemSystem<ExecSpace>& dem, double bottom, double top);
  /// The plate's servo, after every DEM force evaluation (DemSystem's group drive): the force
  /// on the plate, its position, M dV/dt = F - P A along the gradient axis, the backing plane.
  void servo(const std::array<double, 3>& force, double dt, dem::GroupMotion& motion);

 private:
  bool affine_ = false, affine_set_ = false;
  core::ShearCellSpec spec_;
  double density_ = 0, viscosity_ = 0, mean_diameter_ = 0, area_ = 0;
  analysis::CoarseGrainer<ExecSpace> grainer_;
  bool driving_ = false;
  double speed_ = 0, drive_start_ = 0, gap_at_start_ = 0, strain_ = 0, last_time_ = 0;
  std::array<std::size_t, 2> wall_grains_{};
  /// The top wall: a rigid plate of grains (DemSystem's group 2) whose mass is its grains' mass
  /// times plate_mass_factor; position is its displacement along the gradient axis since the
  /// groups were assigned, backing the lowest plate-grain centre then ("shear_cell.plate").
  struct Plate {
    double mass = 0, position = 0, backing = 0;
    std::array<double, 3> force{};  // on the plate at the last step [N]
  } plate_;
  // Steady-state sums.
  double n_ = 0, sum_i_ = 0, sum_iv_ = 0, sum_mu_ = 0, sum_phi_ = 0, sum_p_ = 0, sum_mu_wall_ = 0, sum_rate_ = 0;
  double sum_mu2_ = 0, sum_i2_ = 0, sum_plane_ = 0;
};

}  // namespace shoal::sim
