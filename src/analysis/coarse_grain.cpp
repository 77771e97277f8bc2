#include "analysis/coarse_grain.hpp"

#include "parallel/view_exchange.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace shoal::analysis {

namespace {

// Per-bin sums (weights w: the grain's volume fraction in the bin; dx from the bin centre).
enum Acc : int {
  aW = 0,       // sum w
  aVs = 1,      // sum w V_p
  aM = 2,       // sum w m
  aMv = 3,      // sum w m v (3)
  aDx = 6,      // sum w dx (3)
  aDxDx = 9,    // sum w dx dx^T (xx yy zz xy xz yz)
  aV = 15,      // sum w v (3)
  aVDx = 18,    // sum w v_a dx_b (9, a*3+b)
  aS = 27,      // sum w S (6)
  aMvv = 33,    // sum w m v v^T (6)
  aD = 39,      // sum w d
  kAccCount = 40
};

constexpr int kMaxSlabs = 3;  // bins per axis a grain can touch (bins at least one diameter)

struct CgAxis {
  double lo, h, length;
  int n;
  bool periodic;
};

/// The bins along one axis a sphere (centre c, radius r) overlaps and its volume fraction in each.
KOKKOS_INLINE_FUNCTION int slab_weights(const CgAxis& a, double c, double r, int* bin, double* w, double* centre) {
  const int k0 = static_cast<int>(floor((c - r - a.lo) / a.h));
  const int k1 = static_cast<int>(floor((c + r - a.lo) / a.h));
  int count = 0;
  for (int k = k0; k <= k1 && count < kMaxSlabs; ++k) {
    const double lower = a.lo + k * a.h;
    const double f = sphere_fraction_below((lower + a.h - c) / r) - sphere_fraction_below((lower - c) / r);
    if (f <= 0) continue;
    int target = k;
    if (a.periodic) target = ((k % a.n) + a.n) % a.n;
    else target = k < 0 ? 0 : (k > a.n - 1 ? a.n - 1 : k);
    bin[count] = target;
    w[count] = f;
    double dx = c - (a.lo + (target + 0.5) * a.h);
    if (a.periodic) dx -= a.length * floor(dx / a.length + 0.5);
    centre[count] = dx;
    ++count;
  }
  return count;
}

/// 3x3 inverse by the adjugate; false when singular relative to the matrix' scale.
KOKKOS_INLINE_FUNCTION bool invert3(const double m[3][3], double inv[3][3]) {
  const double c00 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
  const double c01 = m[1][2] * m[2][0] - m[1][0] * m[2][2];
  const double c02 = m[1][0] * m[2][1] - m[1][1] * m[2][0];
  const double det = m[0][0] * c00 + m[0][1] * c01 + m[0][2] * c02;
  const double scale = (fabs(m[0][0]) + fabs(m[1][1]) + fabs(m[2][2])) / 3;
  if (!(fabs(det) > 1e-6 * scale * scale * scale) || scale <= 0) return false;
  const double s = 1.0 / det;
  inv[0][0] = c00 * s;
  inv[1][0] = c01 * s;
  inv[2][0] = c02 * s;
  inv[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * s;
  inv[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * s;
  inv[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * s;
  inv[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * s;
  inv[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * s;
  inv[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * s;
  return true;
}

}  // namespace

const std::vector<std::string>& cg_field_names() {
  static const std::vector<std::string> names = {
      "packing_fraction", "porosity", "grains", "velocity_x", "velocity_y", "velocity_z",
      "L_xx", "L_xy", "L_xz", "L_yx", "L_yy", "L_yz", "L_zx", "L_zy", "L_zz",
      "volumetric_strain_rate", "deviatoric_strain_rate",
      "stress_xx", "stress_yy", "stress_zz", "stress_xy", "stress_xz", "stress_yz",
      "pressure", "shear_stress", "friction", "inertial_number", "viscous_number", "K", "log10_I_over_Iv",
      "pore_pressure", "excess_pore_pressure", "effective_normal_stress", "normalised_pore_pressure",
      "shear_zone"};
  return names;
}

template <class ExecSpace>
CoarseGrainer<ExecSpace>::CoarseGrainer(const CgSettings& settings, ExecSpace space) : s_(settings), space_(space) {
  for (int a = 0; a < 3; ++a) {
    const auto ua = std::size_t(a);
    nb_[ua] = std::max(1, s_.bins[ua]);
    h_[ua] = (s_.hi[ua] - s_.lo[ua]) / nb_[ua];
    if (!(h_[ua] > 0)) throw std::runtime_error("shoal::analysis: coarse-graining needs a domain of positive size");
  }
}

template <class ExecSpace>
int CoarseGrainer<ExecSpace>::bin_of(const std::array<double, 3>& p) const {
  int k[3];
  for (int a = 0; a < 3; ++a) {
    const auto ua = std::size_t(a);
    k[a] = std::clamp(static_cast<int>(std::floor((p[ua] - s_.lo[ua]) / h_[ua])), 0, nb_[ua] - 1);
  }
  return bin_index(k[0], k[1], k[2]);
}

template <class ExecSpace>
std::vector<std::array<double, 3>> CoarseGrainer<ExecSpace>::bin_centres() const {
  std::vector<std::array<double, 3>> c(static_cast<std::size_t>(bin_count()));
  for (int k = 0; k < nb_[2]; ++k)
    for (int j = 0; j < nb_[1]; ++j)
      for (int i = 0; i < nb_[0]; ++i)
        c[std::size_t(bin_index(i, j, k))] = {s_.lo[0] + (i + 0.5) * h_[0], s_.lo[1] + (j + 0.5) * h_[1],
                                              s_.lo[2] + (k + 0.5) * h_[2]};
  return c;
}

template <class ExecSpace>
void CoarseGrainer<ExecSpace>::compute(const Kokkos::View<double* [3], memory_space>& x,
                                       const Kokkos::View<double* [3], memory_space>& v,
                                       const Kokkos::View<double*, memory_space>& radius,
                                       const Kokkos::View<double* [6], memory_space>& stress,
                                       double mass_per_cubed_radius, const std::vector<double>& pore_pressure,
                                       const std::vector<double>& excess_pore_pressure, int grains) {
  const int nbins = bin_count();
  const int n = grains >= 0 ? grains : static_cast<int>(radius.extent(0));
  Kokkos::View<double**, memory_space> acc("shoal::analysis::cg_sums", nbins, int(kAccCount));
  CgAxis ax[3];
  for (int a = 0; a < 3; ++a) {
    const auto ua = std::size_t(a);
    ax[a] = {s_.lo[ua], h_[ua], s_.hi[ua] - s_.lo[ua], nb_[ua], s_.periodic[ua]};
  }
  const CgAxis a0 = ax[0], a1 = ax[1], a2 = ax[2];
  const int nx = nb_[0], ny = nb_[1];
  const bool has_stress = stress.extent(0) == std::size_t(n) && n > 0;
  const double m3 = mass_per_cubed_radius;
  Kokkos::parallel_for(
      "shoal::analysis::cg_deposit", Kokkos::RangePolicy<ExecSpace>(space_, 0, n), KOKKOS_LAMBDA(int i) {
        const double r = radius(i);
        const double vol = 4.0 / 3.0 * 3.14159265358979323846 * r * r * r, m = m3 * r * r * r;
        int bx[kMaxSlabs], by[kMaxSlabs], bz[kMaxSlabs];
        double wx[kMaxSlabs], wy[kMaxSlabs], wz[kMaxSlabs], cx[kMaxSlabs], cy[kMaxSlabs], cz[kMaxSlabs];
        const int nxs = slab_weights(a0, x(i, 0), r, bx, wx, cx);
        const int nys = slab_weights(a1, x(i, 1), r, by, wy, cy);
        const int nzs = slab_weights(a2, x(i, 2), r, bz, wz, cz);
        const double vi[3] = {v(i, 0), v(i, 1), v(i, 2)};
        for (int p = 0; p < nxs; ++p)
          for (int q = 0; q < nys; ++q)
            for (int s = 0; s < nzs; ++s) {
              const double w = wx[p] * wy[q] * wz[s];
              const int b = bx[p] + nx * (by[q] + ny * bz[s]);
              const double dx[3] = {cx[p], cy[q], cz[s]};
              auto put = [&](int c, double value) { Kokkos::atomic_add(&acc(b, c), value); };
              put(aW, w);
              put(aVs, w * vol);
              put(aM, w * m);
              put(aD, w * 2 * r);
              for (int c = 0; c < 3; ++c) {
                put(aMv + c, w * m * vi[c]);
                put(aDx + c, w * dx[c]);
                put(aV + c, w * vi[c]);
                for (int d = 0; d < 3; ++d) put(aVDx + 3 * c + d, w * vi[c] * dx[d]);
              }
              put(aDxDx + 0, w * dx[0] * dx[0]);
              put(aDxDx + 1, w * dx[1] * dx[1]);
              put(aDxDx + 2, w * dx[2] * dx[2]);
              put(aDxDx + 3, w * dx[0] * dx[1]);
              put(aDxDx + 4, w * dx[0] * dx[2]);
              put(aDxDx + 5, w * dx[1] * dx[2]);
              if (has_stress)
                for (int c = 0; c < 6; ++c) put(aS + c, w * stress(i, c));
              put(aMvv + 0, w * m * vi[0] * vi[0]);
              put(aMvv + 1, w * m * vi[1] * vi[1]);
              put(aMvv + 2, w * m * vi[2] * vi[2]);
              put(aMvv + 3, w * m * vi[0] * vi[1]);
              put(aMvv + 4, w * m * vi[0] * vi[2]);
              put(aMvv + 5, w * m * vi[1] * vi[2]);
            }
      });

  // A distributed run: each process binned its own grains; every sum above is additive, so the
  // bins' sums over processes (rank order: the same bits on each) are those of all the grains.
  parallel::sum_over_processes(space_, acc);
  Kokkos::View<double**, memory_space> out("shoal::analysis::cg_fields", nbins, int(kFieldCount));
  const double bin_volume = h_[0] * h_[1] * h_[2];
  const double rho_s = s_.grain_density, mu_f = s_.fluid_viscosity, alpha = s_.alpha, min_w = s_.min_grains;
  const bool kinetic = s_.kinetic;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Kokkos::parallel_for(
      "shoal::analysis::cg_finalize", Kokkos::RangePolicy<ExecSpace>(space_, 0, nbins), KOKKOS_LAMBDA(int b) {
        for (int f = 0; f < kFieldCount; ++f) out(b, f) = nan;
        const double W = acc(b, aW);
        out(b, kPhi) = acc(b, aVs) / bin_volume;
        out(b, kPorosity) = 1 - out(b, kPhi);
        out(b, kGrains) = W;
        if (!(W >= min_w)) return;
        const double M = acc(b, aM);
        double vbar[3], xbar[3], vm[3];
        for (int c = 0; c < 3; ++c) {
          vm[c] = acc(b, aMv + c) / M;
          vbar[c] = acc(b, aV + c) / W;
          xbar[c] = acc(b, aDx + c) / W;
          out(b, kVx + c) = vm[c];
        }
        const int sym[3][3] = {{0, 3, 4}, {3, 1, 5}, {4, 5, 2}};
        double cxx[3][3], cvx[3][3], inv[3][3];
        for (int c = 0; c < 3; ++c)
          for (int d = 0; d < 3; ++d) {
            cxx[c][d] = acc(b, aDxDx + sym[c][d]) - W * xbar[c] * xbar[d];
            cvx[c][d] = acc(b, aVDx + 3 * c + d) - W * vbar[c] * xbar[d];
          }
        double L[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
        const bool gradient = invert3(cxx, inv);
        if (gradient)
          for (int c = 0; c < 3; ++c)
            for (int d = 0; d < 3; ++d) {
              double s = 0;
              for (int e = 0; e < 3; ++e) s += cvx[c][e] * inv[e][d];
              L[c][d] = s;
              out(b, kLxx + 3 * c + d) = s;
            }
        // Stress, compression positive: -(1/V) sum w S (+ kinetic (1/V) sum w m v'v').
        double sig[6];
        const int pairs[6][2] = {{0, 0}, {1, 1}, {2, 2}, {0, 1}, {0, 2}, {1, 2}};
        for (int c = 0; c < 6; ++c) {
          sig[c] = -acc(b, aS + c) / bin_volume;
          if (kinetic) {
            const int p = pairs[c][0], q = pairs[c][1];
            sig[c] += (acc(b, aMvv + c) - M * vm[p] * vm[q]) / bin_volume;
          }
          out(b, kSxx + c) = sig[c];
        }
        const double P = (sig[0] + sig[1] + sig[2]) / 3;
        const double s0 = sig[0] - P, s1 = sig[1] - P, s2 = sig[2] - P;
        const double tau = sqrt(0.5 * (s0 * s0 + s1 * s1 + s2 * s2) + sig[3] * sig[3] + sig[4] * sig[4] + sig[5] * sig[5]);
        out(b, kPressure) = P;
        out(b, kShearStress) = tau;
        out(b, kEffectiveNormalStress) = P;
        if (P > 0) out(b, kFriction) = tau / P;
        if (!gradient) return;
        const double tr = L[0][0] + L[1][1] + L[2][2];
        double dd = 0;
        for (int c = 0; c < 3; ++c)
          for (int d = 0; d < 3; ++d) {
            const double D = 0.5 * (L[c][d] + L[d][c]) - (c == d ? tr / 3 : 0.0);
            dd += D * D;
          }
        const double gdot = sqrt(2 * dd);
        out(b, kVolumetricRate) = tr;
        out(b, kDeviatoricRate) = gdot;
        if (P > 0) {
          const double d_mean = acc(b, aD) / W;
          const double I = gdot * d_mean / sqrt(P / rho_s);
          out(b, kInertial) = I;
          const double Iv = mu_f > 0 ? mu_f * gdot / P : 0.0;
          if (mu_f > 0) {
            out(b, kViscous) = Iv;
            if (Iv > 0 && I > 0) out(b, kLogIOverIv) = log10(I / Iv);
          }
          out(b, kK) = Iv + alpha * I * I;
        }
      });
  auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), out);
  host_.assign(std::size_t(nbins) * kFieldCount, 0.0);
  for (int b = 0; b < nbins; ++b)
    for (int f = 0; f < kFieldCount; ++f) host_[std::size_t(b) * kFieldCount + std::size_t(f)] = h(b, f);

  // Pore pressure (sampled by the caller at the bin centres) and what follows from it.
  const bool wet = pore_pressure.size() == std::size_t(nbins) && excess_pore_pressure.size() == std::size_t(nbins);
  double max_rate = 0;
  for (int b = 0; b < nbins; ++b) {
    double* row = &host_[std::size_t(b) * kFieldCount];
    if (wet) {
      row[kPorePressure] = pore_pressure[std::size_t(b)];
      row[kExcessPorePressure] = excess_pore_pressure[std::size_t(b)];
      if (row[kEffectiveNormalStress] > 0)
        row[kNormalisedPorePressure] = row[kExcessPorePressure] / row[kEffectiveNormalStress];
    }
    if (std::isfinite(row[kDeviatoricRate])) max_rate = std::max(max_rate, row[kDeviatoricRate]);
  }
  // Shear zone: deviatoric rate at least half the largest, volumetric rate under a tenth of it
  // (deformation at nearly constant volume: the critical state).
  for (int b = 0; b < nbins; ++b) {
    double* row = &host_[std::size_t(b) * kFieldCount];
    if (!std::isfinite(row[kDeviatoricRate])) continue;
    row[kShearZone] = max_rate > 0 && row[kDeviatoricRate] >= 0.5 * max_rate &&
                              std::fabs(row[kVolumetricRate]) < 0.1 * row[kDeviatoricRate]
                          ? 1.0
                          : 0.0;
  }
}

template <class ExecSpace>
io::GridFrame CoarseGrainer<ExecSpace>::frame(double time, std::int64_t step) const {
  io::GridFrame g;
  g.time = time;
  g.step = step;
  g.cells = nb_;
  g.origin = s_.lo;
  g.spacing = h_;
  const auto& names = cg_field_names();
  const std::size_t nbins = std::size_t(bin_count());
  for (int f = 0; f < kFieldCount; ++f) {
    io::RealField field{names[std::size_t(f)], 1, std::vector<double>(nbins)};
    for (std::size_t b = 0; b < nbins; ++b) field.data[b] = host_[b * kFieldCount + std::size_t(f)];
    g.cell_fields.push_back(std::move(field));
  }
  return g;
}

void StrainTracker::add(double time, const std::vector<double>& vol_rate, const std::vector<double>& dev_rate) {
  if (volumetric.size() != vol_rate.size()) {
    volumetric.assign(vol_rate.size(), 0.0);
    deviatoric.assign(vol_rate.size(), 0.0);
  } else if (last_time >= 0) {
    const double dt = time - last_time;
    auto finite = [](double a) { return std::isfinite(a) ? a : 0.0; };
    for (std::size_t k = 0; k < vol_rate.size(); ++k) {
      volumetric[k] += 0.5 * dt * (finite(last_vol_rate[k]) + finite(vol_rate[k]));
      deviatoric[k] += 0.5 * dt * (finite(last_dev_rate[k]) + finite(dev_rate[k]));
    }
  }
  last_vol_rate = vol_rate;
  last_dev_rate = dev_rate;
  last_time = time;
}

#define SHOAL_INSTANTIATE_CG(SPACE) template class CoarseGrainer<SPACE>;
SHOAL_FOR_EACH_EXEC_SPACE(SHOAL_INSTANTIATE_CG)

}  // namespace shoal::analysis
