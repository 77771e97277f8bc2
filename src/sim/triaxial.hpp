// Triaxial test ([triaxial] in the scene): the specimen fills the box of the six domain
// walls; the walls on the high side of each axis are servo-controlled (the low ones stay
// put). Isotropic stages hold each mean stress for stage_time (the first loads the
// specimen, the later ones unload it); the last fifth of each stage is averaged into one
// point (p', eps_v). A drained shear stage then moves the axial wall inward at a constant
// strain rate with the lateral walls held at the confinement, logging q = sigma_1 - sigma_3,
// eps_v and eps_a. Results: triaxial.csv (every log row) and summary.json: the unloading
// compressibility E = d eps_v / d p' (least squares over the unloading points) and the dilation
// strength beta = 1 + (1/2E) d eps_v / d q (least squares over the shear stage up to half the
// largest q), with their ranges. With preparation aids ([triaxial] preparation_friction), the
// first stage compacts the specimen with them, then holds the stress again with the scene's
// [contact] friction before the reference is taken; the packing fractions of both are reported.
#pragma once

#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/scene.hpp"
#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"
#include "sim/observer.hpp"

namespace shoal::sim {

template <class ExecSpace>
class Triaxial final : public Observer<ExecSpace> {
 public:
  using typename Observer<ExecSpace>::Sim;
  Triaxial(const core::Scene& scene, dem::DemSystem<ExecSpace>& dem, const std::string& csv_path, bool append);
  /// Before each step: wall stresses from the last forces, servo velocities, wall positions.
  void before_step(Sim& sim) override;
  /// At log rows: a triaxial.csv row; the run stops once the shear stage is done
  /// ("triaxial_done").
  void after_log(Sim& sim, const LogRow& row) override;
  bool finished() const { return finished_; }
  nlohmann::json summary() const;
  /// "triaxial." keys.
  void save(io::Checkpoint& c) const override;
  void restore(const io::Checkpoint& c, Sim& sim) override;
  /// "triaxial", and its compressibility_E_per_Pa, dilation_strength_beta.
  void summary(nlohmann::json& j, Sim& sim) override;

 private:
  struct Point {
    double p = 0, q = 0, eps_v = 0, eps_a = 0, sigma1 = 0, sigma3 = 0;
  };
  Point measure(dem::DemSystem<ExecSpace>& dem) const;
  core::TriaxialSpec spec_;
  double dt_ = 0;
  /// The isotropic stress the walls hold now: the preparation stress while the aids are on
  /// (when the scene sets one), otherwise the stage's.
  double stage_target() const {
    if (aids_on_ && spec_.preparation_stress > 0) return spec_.preparation_stress;
    return spec_.stresses[std::size_t(stage_)];
  }
  double scene_contact_friction_ = 0, scene_contact_rolling_ = 0;  // [contact]: after the aids
  int lo_[3] = {-1, -1, -1}, hi_[3] = {-1, -1, -1};  // wall index of each face
  double volume0_ = 0, length0_ = 0;                  // reference: end of the first stage
  int stage_ = 0;                                     // isotropic stages, then shear (== stresses.size())
  double stage_start_ = 0, shear_start_ = 0;
  bool finished_ = false, reference_set_ = false;
  bool aids_on_ = false;        // the preparation's friction is in force (first stage, first hold)
  double solid_volume_ = 0;     // of the grains [m^3]
  double packing_aided_ = 0;    // packing fraction when the preparation aids came off (0: none)
  double packing_loaded_ = 0;   // at the end of the loading stage (the strains' reference)
  std::vector<Point> stage_points_;                   // one per isotropic stage
  std::vector<Point> shear_points_;
  Point sum_;
  double sum_n_ = 0;
  std::ofstream csv_;  // triaxial.csv, root only
};

}  // namespace shoal::sim
