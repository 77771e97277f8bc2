// shoal command line: run | check | info.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "core/scene.hpp"
#include "kernels/kokkos_compat.hpp"
#include "sim/run.hpp"
#include "shoal/version.hpp"

namespace {

struct KokkosSession {
  explicit KokkosSession(int threads) { shoal::initialize_kokkos(threads); }
  ~KokkosSession() { Kokkos::finalize(); }
};

}  // namespace

int main(int argc, char** argv) {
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
      std::cout << scene.resolved_toml;
      std::cout << "\n# Derived values\n" << shoal::sim::describe_scene(scene).dump(2) << "\n";
      std::cout << "# scene OK: " << check_file << "\n";
      return 0;
    }
    if (*info) {
      KokkosSession kokkos(threads);
      std::cout << shoal::sim::runtime_info().dump(2) << "\n";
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
    std::cerr << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "shoal: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
