// shoal command line: run | check | info | analyze | fit.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "core/scene.hpp"
#include "parallel/communicator.hpp"
#include "parallel/decomposition.hpp"
#include "kernels/kokkos_compat.hpp"
#include "analysis/rheology_fit.hpp"
#include "sim/analyze.hpp"
#include "sim/run.hpp"
#include <fstream>
#include <sstream>
#include <nlohmann/json.hpp>
#include "shoal/version.hpp"

namespace {

struct KokkosSession {
  explicit KokkosSession(int threads) { shoal::initialize_kokkos(threads); }
  ~KokkosSession() { Kokkos::finalize(); }
};

}  // namespace

int main(int argc, char** argv) {
  // Under mpirun every process runs this same program on the same scene; without it, one.
  shoal::parallel::MpiSession mpi(argc, argv);
  shoal::parallel::set_world(shoal::parallel::make_world_communicator());
  const auto& world = shoal::parallel::world();
  CLI::App app{"shoal: performance-portable CFD-DEM for fluid-saturated granular flows"};
  app.set_version_flag("--version", std::string("shoal ") + shoal::version_string + " (" + shoal::git_commit + ")");
  app.require_subcommand(1);
  int threads = 0;

  std::string scene_file, out_dir;
  std::vector<std::string> overrides;
  bool quiet = false;
  auto* run = app.add_subcommand("run", "Run a scene and write the results contract into --out");
  run->add_option("scene", scene_file, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
  run->add_option("--out,-o", out_dir, "Output folder (default results/<scene name>)");
  run->add_option("--set", overrides, "Override a scene key: section.key=value (repeatable)");
  run->add_option("--threads", threads, "Host threads (default: OMP_NUM_THREADS or all cores)");
  run->add_flag("--quiet,-q", quiet, "No progress output");
  std::string restart;
  run->add_option("--restart", restart,
                  "Continue from a checkpoint (OUT/checkpoint.bin of an earlier run of this scene; the output "
                  "folder defaults to the checkpoint's)")
      ->check(CLI::ExistingFile);

  std::string check_file;
  std::vector<std::string> check_overrides;
  auto* check = app.add_subcommand("check", "Validate a scene and print it resolved, with derived values");
  check->add_option("scene", check_file, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
  check->add_option("--set", check_overrides, "Override a scene key: section.key=value (repeatable)");

  std::string analyze_dir;
  shoal::sim::AnalyzeOptions analyze_options;
  auto* analyze = app.add_subcommand(
      "analyze", "Coarse-grain every particle frame of a run into OUTPUT_DIR/analysis (cg_*.h5, cg.xmf, "
                 "cg_probes.csv, rheology_samples.csv, rheology_fit.json)");
  analyze->add_option("output_dir", analyze_dir, "Output folder of a shoal run")->required()->check(CLI::ExistingDirectory);
  analyze->add_option("--out", analyze_options.out_dir, "Where to write (default OUTPUT_DIR/analysis)");
  analyze->add_option("--bin", analyze_options.bin, "Cubic RVE bin size, e.g. \"4 d\" or 0.004 (default: the scene's [coarse_grain], else 4 mean diameters)");
  analyze->add_option("--flowing-fraction", analyze_options.flowing_fraction,
                      "Rheology samples: bins with a deviatoric rate of at least this fraction of the frame's largest");
  analyze->add_option("--alpha", analyze_options.alpha, "K = I_v + alpha I^2");
  analyze->add_option("--min-packing", analyze_options.min_packing, "Rheology samples: dense bins only (packing fraction at least this)");
  analyze->add_option("--max-inertial", analyze_options.max_inertial, "Rheology samples: I at most this (dense regime)");
  analyze->add_option("--threads", threads, "Host threads");
  analyze->add_flag("--breaching", analyze_options.breaching,
                    "Also compare the excess pore pressure ahead of the retreating face with You et al.'s solution "
                    "(breaching.csv; needs E, beta and k)");
  analyze->add_option("--triaxial", analyze_options.triaxial_summary, "summary.json of a triaxial run (E, beta)");
  analyze->add_option("--permeability", analyze_options.permeability_summary, "summary.json of a permeability run (k)");
  analyze->add_option("--E", analyze_options.compressibility, "compressibility dε_v/dp' [1/Pa] (instead of --triaxial)");
  analyze->add_option("--beta", analyze_options.dilation, "dilation strength (instead of --triaxial)");
  analyze->add_option("--k", analyze_options.permeability, "permeability [m^2] (instead of --permeability)");
  analyze->add_option("--row-height", analyze_options.row_height, "height of the examined bin row [m] (default H_i/4)");

  std::string fit_file, fit_law = "mu_i", fit_out;
  shoal::analysis::FitOptions fit_options;
  auto* fit = app.add_subcommand("fit", "Fit mu(I), mu(I_v) or mu(K) to a CSV with columns inertial_number, viscous_number, friction");
  fit->add_option("csv", fit_file, "CSV file with a header row")->required()->check(CLI::ExistingFile);
  fit->add_option("--law", fit_law, "mu_i | mu_iv | mu_k")->check(CLI::IsMember({"mu_i", "mu_iv", "mu_k"}));
  fit->add_option("--alpha", fit_options.alpha, "mu_k: K = I_v + alpha I^2");
  fit->add_flag("--fit-alpha", fit_options.fit_alpha, "mu_k: fit alpha too");
  fit->add_option("--phi-m", fit_options.phi_m, "mu_iv: phi_m of Boyer et al.");
  fit->add_option("--out", fit_out, "Also write the JSON here");

  auto* info = app.add_subcommand("info", "Version, Kokkos version, backends, threads, device");
  info->add_option("--threads", threads, "Host threads");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  try {
    if (*check) {
      const shoal::core::Scene scene = shoal::core::load_scene(check_file, check_overrides);
      auto derived = shoal::sim::describe_scene(scene);
      const auto& world = shoal::parallel::world();
      if (world.size() > 1) {  // under mpirun: the process grid the run would use (or its error)
        const auto grid = shoal::parallel::choose_grid(scene, world.size());
        derived["parallel"] = {{"processes", world.size()}, {"ranks", {grid.dims[0], grid.dims[1], grid.dims[2]}}};
      }
      if (world.root()) {
        std::cout << scene.resolved_toml;
        std::cout << "\n# Derived values\n" << derived.dump(2) << "\n";
        std::cout << "# scene OK: " << check_file << "\n";
      }
      return 0;
    }
    if (*fit) {
      std::ifstream in(fit_file);
      std::string line;
      std::getline(in, line);
      std::vector<std::string> header;
      {
        std::stringstream hs(line);
        std::string cell;
        while (std::getline(hs, cell, ',')) header.push_back(cell);
      }
      auto column = [&](const std::string& name) {
        for (std::size_t k = 0; k < header.size(); ++k)
          if (header[k] == name) return int(k);
        return -1;
      };
      const int ci = column("inertial_number"), cv = column("viscous_number"), cm = column("friction");
      if (cm < 0) throw std::runtime_error(fit_file + ": no 'friction' column");
      shoal::analysis::RheologyData data;
      while (std::getline(in, line)) {
        if (line.empty()) continue;
        std::vector<double> row;
        std::stringstream ls(line);
        std::string cell;
        while (std::getline(ls, cell, ',')) row.push_back(cell.empty() ? 0.0 : std::stod(cell));
        auto get = [&](int c) { return c >= 0 && c < int(row.size()) ? row[std::size_t(c)] : 0.0; };
        if (ci >= 0) data.inertial.push_back(get(ci));
        if (cv >= 0) data.viscous.push_back(get(cv));
        data.friction.push_back(get(cm));
      }
      const auto law = shoal::analysis::rheology_law(fit_law);
      if (law == shoal::analysis::RheologyLaw::mu_k && data.viscous.empty())
        data.viscous.assign(data.friction.size(), 0.0);  // dry: K = alpha I^2
      const auto r = shoal::analysis::fit_rheology(law, data, fit_options);
      nlohmann::json j;
      j["law"] = r.law;
      for (std::size_t k = 0; k < r.names.size(); ++k) {
        j[r.names[k]] = r.values[k];
        j[r.names[k] + "_standard_error"] = r.errors[k];
      }
      j["r_squared"] = r.r_squared;
      j["rms"] = r.rms;
      j["samples"] = r.samples;
      j["converged"] = r.converged;
      if (law == shoal::analysis::RheologyLaw::mu_k && !fit_options.fit_alpha) j["alpha"] = fit_options.alpha;
      j["source"] = fit_file;
      std::cout << j.dump(2) << "\n";
      if (!fit_out.empty()) std::ofstream(fit_out) << j.dump(2) << "\n";
      return r.converged ? 0 : 1;
    }
    if (*analyze) {
      KokkosSession kokkos(threads);
      const auto j = shoal::sim::analyze_output(analyze_dir, analyze_options);
      std::cout << "shoal analyze: " << j["frames"] << " frames coarse-grained into " << j["analysis_dir"].get<std::string>()
                << " (" << j["rheology_samples"] << " rheology samples; fits in rheology_fit.json)\n";
      if (j.contains("breaching")) std::cout << "shoal analyze: breaching " << j["breaching"].dump() << "\n";
      return 0;
    }
    if (*info) {
      KokkosSession kokkos(threads);
      const auto j = shoal::sim::runtime_info();  // a collective: every process asks
      if (world.root()) std::cout << j.dump(2) << "\n";
      return 0;
    }
    if (*run) {
      const shoal::core::Scene scene = shoal::core::load_scene(scene_file, overrides);
      KokkosSession kokkos(threads);
      shoal::sim::RunOptions options;
      options.out_dir = out_dir.empty() ? "results/" + scene.name : out_dir;
      options.restart = restart;
      if (!restart.empty() && out_dir.empty()) {
        const auto parent = std::filesystem::path(restart).parent_path();
        options.out_dir = parent.empty() ? "." : parent.string();
      }
      options.quiet = quiet;
      const auto summary = shoal::sim::run_scene(scene, options);
      if (summary.contains("error")) {
        std::cerr << "shoal: error: " << summary["error"].get<std::string>() << "; last good frame "
                  << options.out_dir << "/" << summary["last_good_frame"].get<std::string>()
                  << " (summary.json and timeseries.csv written)\n";
        return 3;
      }
      if (!world.root()) return 0;
      if (scene.has_particles)
        std::cout << "shoal: " << summary["n_particles"] << " grains, " << summary["steps"] << " steps, "
                  << summary["simulated_time_s"] << " s simulated in " << summary["wall_time_s"]
                  << " s wall (" << summary["particle_steps_per_second"] << " particle-steps/s)\n"
                  << "shoal: results in " << options.out_dir
                  << "/ (summary.json, timeseries.csv, particles.xmf for ParaView)\n";
      else
        std::cout << "shoal: " << summary["fluid_cells"] << " fluid cells, " << summary["steps"] << " steps, "
                  << summary["simulated_time_s"] << " s simulated in " << summary["wall_time_s"]
                  << " s wall (" << summary["cell_steps_per_second"] << " cell-steps/s)\n"
                  << "shoal: results in " << options.out_dir
                  << "/ (summary.json, timeseries.csv, fields.xmf for ParaView)\n";
      return 0;
    }
  } catch (const shoal::core::SceneError& e) {
    // Every process reads the same scene and fails alike: one message, exit 2 everywhere.
    if (world.root()) std::cerr << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    // An error may be one process's alone: the others would wait at the next collective.
    if (world.size() > 1) world.abort(std::string("shoal: error: ") + e.what());
    std::cerr << "shoal: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
