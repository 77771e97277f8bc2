#include "sim/analyze.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <stdexcept>

#include <Eigen/Dense>
#include <unsupported/Eigen/NonLinearOptimization>
#include <unsupported/Eigen/NumericalDiff>

#include "analysis/breaching.hpp"
#include "analysis/coarse_grain.hpp"
#include "analysis/rheology_fit.hpp"
#include "core/scene.hpp"
#include "io/atomic_file.hpp"
#include "io/hdf5_io.hpp"
#include "io/xdmf.hpp"
#include "sim/cg_output.hpp"

namespace shoal::sim {

namespace {

using ExecSpace = Kokkos::DefaultExecutionSpace;
using memory_space = ExecSpace::memory_space;
namespace fs = std::filesystem;

const io::RealField* find_field(const std::vector<io::RealField>& fields, const std::string& name) {
  for (const auto& f : fields)
    if (f.name == name) return &f;
  return nullptr;
}

/// Trilinear interpolation of a cell-centred field (clamped at the bounds).
double interpolate(const io::GridFrame& g, const std::vector<double>& data, const std::array<double, 3>& p) {
  int i0[3], i1[3];
  double t[3];
  for (int a = 0; a < 3; ++a) {
    const auto ua = std::size_t(a);
    const int n = g.cells[ua];
    const double s = std::clamp((p[ua] - g.origin[ua]) / g.spacing[ua] - 0.5, 0.0, double(n - 1));
    const int k = std::min(static_cast<int>(std::floor(s)), std::max(0, n - 2));
    i0[a] = k;
    i1[a] = std::min(k + 1, n - 1);
    t[a] = n > 1 ? s - k : 0.0;
  }
  auto at = [&](int i, int j, int k) {
    return data[std::size_t(i) + std::size_t(g.cells[0]) * (std::size_t(j) + std::size_t(g.cells[1]) * std::size_t(k))];
  };
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int i = c & 1 ? i1[0] : i0[0], j = c & 2 ? i1[1] : i0[1], k = c & 4 ? i1[2] : i0[2];
    const double w = (c & 1 ? t[0] : 1 - t[0]) * (c & 2 ? t[1] : 1 - t[1]) * (c & 4 ? t[2] : 1 - t[2]);
    v += w * at(i, j, k);
  }
  return v;
}

template <class View>
View device_copy(const std::vector<double>& flat, std::size_t n, const char* label) {
  View v(std::string(label), n);
  auto h = Kokkos::create_mirror_view(v);
  const std::size_t comps = flat.size() / std::max<std::size_t>(n, 1);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t c = 0; c < comps; ++c) {
      if constexpr (View::rank == 1) h(i) = flat[i];
      else h(i, c) = flat[comps * i + c];
    }
  Kokkos::deep_copy(v, h);
  return v;
}

/// sigma_3(x_hat) = s_inf - s0 exp(-eta x_hat) by Levenberg-Marquardt (eta through its log).
struct Sigma3Fit {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
  const std::vector<double>* x;
  const std::vector<double>* y;
  int inputs() const { return 3; }
  int values() const { return int(x->size()); }
  int operator()(const Eigen::VectorXd& q, Eigen::VectorXd& r) const {
    for (std::size_t k = 0; k < x->size(); ++k) r(long(k)) = q(0) - q(1) * std::exp(-std::exp(q(2)) * (*x)[k]) - (*y)[k];
    return 0;
  }
};

template <class Row>
nlohmann::json breaching_analysis(const core::Scene& scene, const std::vector<Row>& rows, double h, int fa, double row_y,
                                  const AnalyzeOptions& o, const fs::path& out) {
  nlohmann::json j;
  auto read = [](const std::string& path, const char* key, double given) {
    if (given > 0 || path.empty()) return given;
    std::ifstream in(path);
    if (!in) throw std::runtime_error("shoal analyze: cannot read " + path);
    const auto s = nlohmann::json::parse(in);
    if (!s.contains(key) || !s[key].is_number()) throw std::runtime_error("shoal analyze: " + path + " has no " + key);
    return s[key].get<double>();
  };
  analysis::BreachingParameters bp;
  bp.compressibility = read(o.triaxial_summary, "compressibility_E_per_Pa", o.compressibility);
  bp.dilation = read(o.triaxial_summary, "dilation_strength_beta", o.dilation);
  bp.permeability = read(o.permeability_summary, "permeability_m2", o.permeability);
  bp.viscosity = scene.fluid.enabled ? scene.fluid.viscosity : 1e-3;
  j["row_height_m"] = row_y;
  j["compressibility_E_per_Pa"] = bp.compressibility;
  j["dilation_strength_beta"] = bp.dilation;
  j["permeability_m2"] = bp.permeability;
  if (!(bp.compressibility > 0 && bp.permeability > 0)) {
    j["error"] = "needs E and k (--triaxial/--permeability summaries or --E/--k)";
    return j;
  }
  // Face: where the row's packing fraction first falls below half its initial value near the back wall.
  const double lo = scene.lo[std::size_t(fa)];
  double first_gate = 0;
  for (const auto& w : scene.walls)
    if (std::isfinite(w.open_time)) first_gate = std::max(first_gate, w.open_time);
  const Row* ref = nullptr;
  for (const auto& r : rows)
    if (r.time >= first_gate) {
      ref = &r;
      break;
    }
  if (!ref || ref->phi.empty()) {
    j["error"] = "no frame after the gate opened";
    return j;
  }
  const double threshold = 0.5 * ref->phi.front();
  std::vector<double> t, face;
  for (const auto& r : rows) {
    if (r.time < first_gate) continue;
    double x = std::numeric_limits<double>::quiet_NaN();
    for (std::size_t i = 1; i < r.phi.size(); ++i)
      if (r.phi[i] < threshold && r.phi[i - 1] >= threshold) {
        const double a = (r.phi[i - 1] - threshold) / (r.phi[i - 1] - r.phi[i]);
        x = lo + (double(i) - 0.5 + a) * h;
        break;
      }
    t.push_back(r.time);
    face.push_back(x);
  }
  // Retreat velocity: least squares of the face position over the frames where it is defined.
  double st = 0, sx = 0, stt = 0, stx = 0, n = 0;
  for (std::size_t k = 0; k < t.size(); ++k)
    if (std::isfinite(face[k])) {
      st += t[k];
      sx += face[k];
      stt += t[k] * t[k];
      stx += t[k] * face[k];
      n += 1;
    }
  const double slope = n > 1 ? (n * stx - st * sx) / (n * stt - st * st) : 0.0;
  j["face_position_m"] = face;
  j["face_times_s"] = t;
  j["face_velocity_m_per_s"] = slope;
  bp.front_velocity = -slope;  // retreat towards the back wall is positive
  if (!(bp.front_velocity > 0)) {
    j["error"] = "the face at this height does not retreat (it advances or stays): no breaching to compare";
    return j;
  }
  // visit(row, i, x_hat) for every bin i behind the face (x_hat > 0) of every frame after the gate.
  auto behind_face = [&](auto&& visit) {
    std::size_t fk = 0;
    for (const auto& r : rows) {
      if (r.time < first_gate) continue;
      const double xf = face[fk++];
      if (!std::isfinite(xf)) continue;
      for (std::size_t i = 0; i < r.sigma3.size(); ++i) {
        const double xh = xf - (lo + (double(i) + 0.5) * h);
        if (xh > 0) visit(r, i, xh);
      }
    }
  };
  // sigma_3 vs distance into the bank, pooled over the frames.
  std::vector<double> xs, ys;
  behind_face([&](const Row& r, std::size_t i, double xh) {
    if (std::isfinite(r.sigma3[i])) {
      xs.push_back(xh);
      ys.push_back(r.sigma3[i]);
    }
  });
  if (xs.size() < 4) {
    j["error"] = "too few bins behind the face to fit sigma_3";
    return j;
  }
  Eigen::VectorXd q(3);
  q << *std::max_element(ys.begin(), ys.end()), *std::max_element(ys.begin(), ys.end()), std::log(1.0 / (2 * h));
  Sigma3Fit fit{&xs, &ys};
  Eigen::NumericalDiff<Sigma3Fit> diff(fit);
  Eigen::LevenbergMarquardt<Eigen::NumericalDiff<Sigma3Fit>> lm(diff);
  lm.minimize(q);
  bp.stress_drop = q(1);
  bp.decay = std::exp(q(2));
  j["sigma3_far_Pa"] = q(0);
  j["stress_drop_s0_Pa"] = bp.stress_drop;
  j["decay_eta_per_m"] = bp.decay;
  j["consolidation_Cv_m2_per_s"] = bp.consolidation();
  j["delta"] = bp.delta();
  // Profiles: measured excess pore pressure vs the analytic one, every frame after the gate.
  std::ofstream csv(out / "breaching.csv");
  csv << "time_s,x_hat_m,excess_pore_pressure_Pa,analytic_Pa,sigma3_Pa\n";
  behind_face([&](const Row& r, std::size_t i, double xh) {
    csv << r.time << ',' << xh << ',' << r.excess[i] << ',' << analysis::breaching_excess_pressure(bp, xh) << ','
        << r.sigma3[i] << '\n';
  });
  j["profiles"] = (out / "breaching.csv").string();
  j["definition"] =
      "row of bins at row_height_m, averaged across the width; face: where the packing fraction first falls below half "
      "the back bin's after the gate opens; v: least-squares retreat speed; sigma_3 = s_inf - s0 exp(-eta x_hat) fitted "
      "over all frames; analytic u(x_hat) of You et al. (2012) with E, beta, k as given";
  return j;
}

}  // namespace

nlohmann::json analyze_output(const std::string& output_dir, const AnalyzeOptions& options) {
  const fs::path dir(output_dir);
  const fs::path scene_file = dir / "scene.resolved.toml";
  if (!fs::exists(scene_file))
    throw std::runtime_error("shoal analyze: " + output_dir + " holds no scene.resolved.toml (not a shoal output folder)");
  std::vector<fs::path> frames;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("particles_", 0) == 0 && e.path().extension() == ".h5") frames.push_back(e.path());
  }
  std::sort(frames.begin(), frames.end());
  if (frames.empty()) throw std::runtime_error("shoal analyze: " + output_dir + " holds no particles_*.h5 frames");
  // A packing-file scene names its file relative to the original scene: the run's first frame
  // holds the same grains.
  std::vector<std::string> overrides;
  {
    std::ifstream in(scene_file);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("generator = 'file'") != std::string::npos || text.find("generator = \"file\"") != std::string::npos)
      overrides.push_back("particles.from=\"" + fs::absolute(frames.front()).string() + "\"");
  }
  if (!options.bin.empty()) {
    overrides.push_back("coarse_grain.bin=" + (std::isdigit(static_cast<unsigned char>(options.bin.back()))
                                                   ? options.bin
                                                   : "\"" + options.bin + "\""));
  }
  core::Scene scene = core::load_scene(scene_file.string(), overrides);
  if (!scene.coarse_grain.enabled) {
    // 4 mean diameters, the middle of the study's 3-5 d.
    io::ParticleFrame first = io::read_particle_frame(frames.front().string());
    const io::RealField* r = find_field(first.reals, "radius");
    double mean = 0;
    for (double x : r->data) mean += 2 * x / double(r->data.size());
    for (std::size_t a = 0; a < 3; ++a)
      scene.coarse_grain.bins[a] = std::max(1, int(std::lround((scene.hi[a] - scene.lo[a]) / (4 * mean))));
    scene.coarse_grain.enabled = true;
  }
  scene.coarse_grain.alpha = options.alpha;
  const fs::path out = options.out_dir.empty() ? dir / "analysis" : fs::path(options.out_dir);
  fs::create_directories(out);
  analysis::CoarseGrainer<ExecSpace> cg(cg_settings(scene));
  io::XdmfGridSeries xdmf((out / "cg.xmf").string());
  const auto centres = cg.bin_centres();
  std::vector<int> probe_bins;
  for (const auto& p : scene.probes) probe_bins.push_back(cg.bin_of(p.position));
  std::ofstream probes_csv(out / "cg_probes.csv");
  probes_csv << cg_probe_header(scene.probes);
  std::ofstream samples(out / "rheology_samples.csv");
  samples << "time_s,x_m,y_m,z_m,inertial_number,viscous_number,K,friction,packing_fraction,pressure_Pa,"
             "deviatoric_strain_rate_per_s,normalised_pore_pressure,shear_zone\n";
  analysis::StrainTracker strain;
  analysis::RheologyData dry, wet;
  // --breaching: per frame, along the flow axis at one height (averaged across the width):
  // packing fraction, least principal stress and excess pore pressure of each bin column.
  struct Row {
    double time;
    std::vector<double> phi, sigma3, excess;
  };
  std::vector<Row> rows;
  const int fa = scene.runout.enabled ? scene.runout.flow_axis : 0, ua = scene.runout.enabled ? scene.runout.up_axis : 1;
  const int wa = 3 - fa - ua;
  const double row_y = options.row_height > 0 ? options.row_height
                                              : scene.lo[std::size_t(ua)] + 0.25 * (scene.runout.enabled ? scene.runout.column_height : scene.hi[std::size_t(ua)] - scene.lo[std::size_t(ua)]);
  const double mass3 = scene.particles.material.density * 4.0 / 3.0 * M_PI;
  const bool fluid = scene.fluid.enabled;
  int written = 0, without_stress = 0;
  for (const auto& path : frames) {
    const io::ParticleFrame f = io::read_particle_frame(path.string());
    const auto* x = find_field(f.reals, "position");
    const auto* v = find_field(f.reals, "velocity");
    const auto* r = find_field(f.reals, "radius");
    const auto* s = find_field(f.reals, "stress_moment");
    if (!x || !v || !r) throw std::runtime_error("shoal analyze: " + path.string() + " lacks position, velocity or radius");
    const std::size_t n = f.n;
    auto dx = device_copy<Kokkos::View<double* [3], memory_space>>(x->data, n, "x");
    auto dv = device_copy<Kokkos::View<double* [3], memory_space>>(v->data, n, "v");
    auto dr = device_copy<Kokkos::View<double*, memory_space>>(r->data, n, "r");
    Kokkos::View<double* [6], memory_space> ds;
    if (s) ds = device_copy<Kokkos::View<double* [6], memory_space>>(s->data, n, "s");
    else ++without_stress;
    std::vector<double> pore, excess;
    const std::string stem = path.filename().string().substr(std::string("particles_").size());
    const fs::path field_file = dir / ("fields_" + stem);
    if (fluid && fs::exists(field_file)) {
      const io::GridFrame g = io::read_grid_frame(field_file.string());
      const auto* p = find_field(g.cell_fields, "pressure");
      const auto* pe = find_field(g.cell_fields, "pressure_excess");
      if (p && pe)
        for (const auto& c : centres) {
          pore.push_back(interpolate(g, p->data, c));
          excess.push_back(interpolate(g, pe->data, c));
        }
    }
    cg.compute(dx, dv, dr, ds, mass3, pore, excess);
    char name[64];
    std::snprintf(name, sizeof name, "cg_%06d.h5", written++);
    const io::GridFrame frame = cg.frame(f.time, f.step);
    io::write_grid_frame((out / name).string(), frame);
    xdmf.add(name, frame);
    // Probes and accumulated strain.
    std::vector<double> vol, dev;
    for (int b : probe_bins) {
      vol.push_back(cg.value(b, analysis::kVolumetricRate));
      dev.push_back(cg.value(b, analysis::kDeviatoricRate));
    }
    strain.add(f.time, vol, dev);
    probes_csv << cg_probe_row(f.time, cg, probe_bins, strain);
    if (options.breaching) {
      Row row{f.time, {}, {}, {}};
      const int nf = scene.coarse_grain.bins[std::size_t(fa)], nw = scene.coarse_grain.bins[std::size_t(wa)];
      std::array<double, 3> probe = centres.front();
      probe[std::size_t(ua)] = row_y;
      for (int i = 0; i < nf; ++i) {
        double phi = 0, s3 = 0, pe = 0, n = 0;
        for (int k = 0; k < nw; ++k) {
          std::array<double, 3> q = probe;
          q[std::size_t(fa)] = scene.lo[std::size_t(fa)] + (i + 0.5) * cg.spacing()[std::size_t(fa)];
          q[std::size_t(wa)] = scene.lo[std::size_t(wa)] + (k + 0.5) * cg.spacing()[std::size_t(wa)];
          const int b = cg.bin_of(q);
          const double sxx = cg.value(b, analysis::kSxx), syy = cg.value(b, analysis::kSyy), szz = cg.value(b, analysis::kSzz);
          if (!std::isfinite(sxx)) continue;
          Eigen::Matrix3d m;
          m << sxx, cg.value(b, analysis::kSxy), cg.value(b, analysis::kSxz), cg.value(b, analysis::kSxy), syy,
              cg.value(b, analysis::kSyz), cg.value(b, analysis::kSxz), cg.value(b, analysis::kSyz), szz;
          Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(m, Eigen::EigenvaluesOnly);
          phi += cg.value(b, analysis::kPhi);
          s3 += es.eigenvalues()(0);  // ascending: the least principal (compression positive) stress
          pe += std::isfinite(cg.value(b, analysis::kExcessPorePressure)) ? cg.value(b, analysis::kExcessPorePressure) : 0.0;
          n += 1;
        }
        const double nan = std::numeric_limits<double>::quiet_NaN();
        row.phi.push_back(n > 0 ? phi / n : 0.0);
        row.sigma3.push_back(n > 0 ? s3 / n : nan);
        row.excess.push_back(n > 0 ? pe / n : nan);
      }
      rows.push_back(std::move(row));
    }
    // Rheology samples: the flowing bins.
    double max_rate = 0;
    for (int b = 0; b < cg.bin_count(); ++b)
      if (std::isfinite(cg.value(b, analysis::kDeviatoricRate)))
        max_rate = std::max(max_rate, cg.value(b, analysis::kDeviatoricRate));
    for (int b = 0; b < cg.bin_count(); ++b) {
      const double rate = cg.value(b, analysis::kDeviatoricRate), mu = cg.value(b, analysis::kFriction);
      const double I = cg.value(b, analysis::kInertial), Iv = cg.value(b, analysis::kViscous);
      if (!(rate >= options.flowing_fraction * max_rate) || !(max_rate > 0) || !std::isfinite(mu) || !(I > 0)) continue;
      // Dense flow only: the loose, nearly unconfined bins of the free surface and the flying front
      // (contact stress of a few chains: mu up to sqrt(3), I >> 1) are not the rheology in question.
      if (!(cg.value(b, analysis::kPhi) >= options.min_packing) || !(I <= options.max_inertial)) continue;
      const auto& c = centres[std::size_t(b)];
      samples << f.time << ',' << c[0] << ',' << c[1] << ',' << c[2] << ',' << I << ',' << Iv << ','
              << cg.value(b, analysis::kK) << ',' << mu << ',' << cg.value(b, analysis::kPhi) << ','
              << cg.value(b, analysis::kPressure) << ',' << rate << ','
              << cg.value(b, analysis::kNormalisedPorePressure) << ',' << cg.value(b, analysis::kShearZone) << '\n';
      dry.inertial.push_back(I);
      dry.friction.push_back(mu);
      if (fluid && Iv > 0) {
        wet.inertial.push_back(I);
        wet.viscous.push_back(Iv);
        wet.friction.push_back(mu);
      }
    }
  }
  xdmf.write();
  nlohmann::json j;
  j["output_dir"] = output_dir;
  j["analysis_dir"] = out.string();
  j["frames"] = written;
  j["frames_without_stress"] = without_stress;
  j["bins"] = scene.coarse_grain.bins;
  j["bin_size_m"] = cg.spacing();
  j["rheology_samples"] = dry.friction.size();
  j["flowing_fraction"] = options.flowing_fraction;
  j["min_packing"] = options.min_packing;
  j["max_inertial"] = options.max_inertial;
  auto put_fit = [&](analysis::RheologyLaw law, const analysis::RheologyData& d, analysis::FitOptions o) {
    nlohmann::json fj;
    try {
      const auto fit = analysis::fit_rheology(law, d, o);
      for (std::size_t k = 0; k < fit.names.size(); ++k)
        fj[fit.names[k]] = {{"value", fit.values[k]}, {"standard_error", fit.errors[k]}};
      fj["r_squared"] = fit.r_squared;
      fj["rms"] = fit.rms;
      fj["samples"] = fit.samples;
      fj["converged"] = fit.converged;
    } catch (const std::exception& e) {
      fj["error"] = e.what();
    }
    return fj;
  };
  analysis::FitOptions fo;
  fo.alpha = options.alpha;
  nlohmann::json fits;
  if (fluid) {
    fits["mu_iv"] = put_fit(analysis::RheologyLaw::mu_iv, wet, fo);
    fits["mu_k"] = put_fit(analysis::RheologyLaw::mu_k, wet, fo);
  } else {
    fits["mu_i"] = put_fit(analysis::RheologyLaw::mu_i, dry, fo);
    // Dry: K = alpha I^2.
    analysis::RheologyData k = dry;
    k.viscous.assign(dry.friction.size(), 0.0);
    fits["mu_k"] = put_fit(analysis::RheologyLaw::mu_k, k, fo);
  }
  fits["alpha"] = options.alpha;
  j["fits"] = fits;
  io::write_text_file_atomic((out / "rheology_fit.json").string(), j.dump(2) + "\n");
  if (options.breaching) {
    j["breaching"] = breaching_analysis(scene, rows, cg.spacing()[std::size_t(fa)], fa, row_y, options, out);
    io::write_text_file_atomic((out / "breaching.json").string(), j["breaching"].dump(2) + "\n");
  }
  return j;
}

}  // namespace shoal::sim
