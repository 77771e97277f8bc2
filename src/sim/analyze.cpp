#include "sim/analyze.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <stdexcept>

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
    // Rheology samples: the flowing bins.
    double max_rate = 0;
    for (int b = 0; b < cg.bin_count(); ++b)
      if (std::isfinite(cg.value(b, analysis::kDeviatoricRate)))
        max_rate = std::max(max_rate, cg.value(b, analysis::kDeviatoricRate));
    for (int b = 0; b < cg.bin_count(); ++b) {
      const double rate = cg.value(b, analysis::kDeviatoricRate), mu = cg.value(b, analysis::kFriction);
      const double I = cg.value(b, analysis::kInertial), Iv = cg.value(b, analysis::kViscous);
      if (!(rate >= options.flowing_fraction * max_rate) || !(max_rate > 0) || !std::isfinite(mu) || !(I > 0)) continue;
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
  return j;
}

}  // namespace shoal::sim
