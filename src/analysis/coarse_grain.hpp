// Coarse-graining of grain data into continuum fields on Representative Volume Elements
// (RVEs): a regular grid of box bins over the domain, computed in Kokkos kernels.
//
// Each grain is split among the bins by the exact volume fraction of its sphere in each
// axis' slab (a separable weight w = f_x f_y f_z; the weights of a grain sum to one, so
// solid volume, mass and stress are conserved exactly). Per bin:
//   packing fraction      phi = sum w V_p / V_bin
//   velocity              mass-weighted mean
//   velocity gradient     L = C_vx C_xx^-1 by weighted least squares (Rycroft et al. 2009)
//   stress                sigma = -(1/V_bin) sum w S_i (compression positive), S_i the grain's
//                         contact moment sum_c b (x) F (analysis::grain_stress), plus
//                         optionally the kinetic part (1/V) sum w m v'v'
//   P = tr(sigma)/3, tau = sqrt(s:s / 2) (s the deviator), gamma_dot = sqrt(2 D':D')
//   mu = tau / sigma'_n with sigma'_n = P (the contact stress is the effective stress in
//   CFD-DEM: the pore fluid's pressure acts on the grains through the fluid force, not through
//   contacts); I = gamma_dot d / sqrt(P / rho_s), I_v = mu_f gamma_dot / P, K = I_v + alpha I^2.
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Kokkos_Core.hpp>

#include "io/hdf5_io.hpp"
#include "kernels/kokkos_compat.hpp"

namespace shoal::analysis {

/// Fraction of a sphere's volume below the plane at signed distance u r from its centre.
KOKKOS_INLINE_FUNCTION double sphere_fraction_below(double u) {
  u = u < -1 ? -1.0 : (u > 1 ? 1.0 : u);
  return 0.25 * (1 + u) * (1 + u) * (2 - u);
}

struct CgSettings {
  std::array<int, 3> bins{1, 1, 1};
  std::array<double, 3> lo{}, hi{};
  std::array<bool, 3> periodic{};
  double grain_density = 2500;  // rho_s [kg/m^3]
  double fluid_viscosity = 0;   // mu_f [Pa s] (0: dry, no I_v, K = alpha I^2)
  double alpha = 1.232;         // K = I_v + alpha I^2 (the study's value)
  double min_grains = 3;        // bins holding fewer grains (sum of weights) are left blank (NaN)
  bool kinetic = false;         // add the kinetic (streaming) stress
};

/// The fields of one coarse-graining, one row per bin (x fastest, then y, then z).
enum CgField : int {
  kPhi, kPorosity, kGrains, kVx, kVy, kVz,
  kLxx, kLxy, kLxz, kLyx, kLyy, kLyz, kLzx, kLzy, kLzz,  // L_ab = dv_a / dx_b
  kVolumetricRate, kDeviatoricRate,
  kSxx, kSyy, kSzz, kSxy, kSxz, kSyz,
  kPressure, kShearStress, kFriction, kInertial, kViscous, kK, kLogIOverIv,
  kPorePressure, kExcessPorePressure, kEffectiveNormalStress, kNormalisedPorePressure, kShearZone,
  kFieldCount
};
/// Names as written to cg_*.h5 (and CSV columns).
const std::vector<std::string>& cg_field_names();

template <class ExecSpace>
class CoarseGrainer {
 public:
  using memory_space = typename ExecSpace::memory_space;
  explicit CoarseGrainer(const CgSettings& settings, ExecSpace space = ExecSpace());

  /// Coarse-grains the grains (x, v, radius; `stress` the per-grain contact moments, may be
  /// empty; mass = mass_per_cubed_radius r^3). `pore_pressure` and `excess_pore_pressure`,
  /// one value per bin centre (bin_centres()), may be empty (dry). `grains`: the first rows
  /// to bin (-1: every row). In a distributed run each process bins its own grains and the
  /// bins' sums are summed over processes. Results stay on the host, the same on every process.
  void compute(const Kokkos::View<double* [3], memory_space>& x, const Kokkos::View<double* [3], memory_space>& v,
               const Kokkos::View<double*, memory_space>& radius,
               const Kokkos::View<double* [6], memory_space>& stress, double mass_per_cubed_radius,
               const std::vector<double>& pore_pressure = {}, const std::vector<double>& excess_pore_pressure = {},
               int grains = -1);

  int bin_count() const { return nb_[0] * nb_[1] * nb_[2]; }
  int bin_index(int i, int j, int k) const { return i + nb_[0] * (j + nb_[1] * k); }
  /// Bin holding point p (clamped into the grid).
  int bin_of(const std::array<double, 3>& p) const;
  std::vector<std::array<double, 3>> bin_centres() const;
  std::array<double, 3> spacing() const { return h_; }
  const CgSettings& settings() const { return s_; }
  /// Field f of bin b after compute() (NaN where the bin holds too few grains).
  double value(int b, int f) const { return host_[std::size_t(b) * kFieldCount + std::size_t(f)]; }
  /// Every field as a grid frame for cg_*.h5 / cg.xmf.
  io::GridFrame frame(double time, std::int64_t step) const;

 private:
  CgSettings s_;
  ExecSpace space_;
  std::array<int, 3> nb_{};
  std::array<double, 3> h_{};
  std::vector<double> host_;
};

/// Accumulated strain at fixed points: the volumetric and deviatoric strain rates of the bin
/// holding each point integrated over time (trapezoidal between compute() calls).
struct StrainTracker {
  std::vector<double> volumetric, deviatoric, last_vol_rate, last_dev_rate;
  double last_time = -1;
  void add(double time, const std::vector<double>& vol_rate, const std::vector<double>& dev_rate);
};

}  // namespace shoal::analysis
