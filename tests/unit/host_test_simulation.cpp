// The run driver (sim::Simulation through run_scene) on a small settling bed: a run continued
// from its checkpoint is the run that never stopped, to the bit; the checkpoint holds the keys
// of the restart format whether or not the scene has the observers that own them; bad numbers
// stop the run at the row that shows them and keep the last good frame.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "core/scene.hpp"
#include "io/checkpoint.hpp"
#include "sim/run.hpp"

namespace shoal::sim {
namespace {

namespace fs = std::filesystem;

// 48 grains poured into a box: 1000 steps of 2e-6 s at most, a log row every 20 steps.
const char* kBed = R"(
[scene]
name = "driver_bed"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["6 d", "12 d", "4 d"]
[particles]
count = 48
diameter = "1 d"
diameter_std = 0.1
region_lo = [0.0, "1 d", 0.0]
spacing_factor = 1.2
seed = 3
[particles.material]
youngs_modulus = 1.0e7
[time]
t_end = 0.002
dt = 2e-6
force_dt = true
[output]
interval = 0.0004
log_interval = 0.00004
progress = "never"
)";

// The bed with the runout tracker (its at-rest watch on from t = 0) and a preparation that
// never comes to rest: both keep state in the checkpoint's shared "run.*" keys.
const char* kTracked = R"(
[runout]
flow_axis = "x"
up_axis = "y"
column_length = "6 d"
column_height = "12 d"
stop_when_still = 1.0
still_after = 0.0
[preparation]
trim_height = "10 d"
rest_kinetic_energy = 1e-30
packing_region_lo = [0.0, 0.0, 0.0]
packing_region_hi = ["6 d", "10 d", "4 d"]
bulk_margin = "1 d"
)";

class SimulationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "shoal_sim_test.XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    directory_ = pattern;
  }
  void TearDown() override { fs::remove_all(directory_); }

  nlohmann::json run(const std::string& text, const std::string& out, const std::vector<std::string>& overrides,
                     const std::string& restart = "") {
    const core::Scene scene = core::load_scene_text(text, "driver_bed.toml", overrides);
    RunOptions options;
    options.out_dir = (directory_ / out).string();
    options.quiet = true;
    options.restart = restart;
    return run_scene(scene, options);
  }
  std::string file(const std::string& out, const std::string& name) const {
    std::ifstream in(directory_ / out / name, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }
  std::string path(const std::string& out, const std::string& name) const { return (directory_ / out / name).string(); }

  fs::path directory_;
};

TEST_F(SimulationTest, RestartContinuesTheRunToTheBit) {
  const std::string scene = std::string(kBed) + kTracked;
  const auto straight = run(scene, "straight", {});
  ASSERT_EQ(straight["stopped_by"], "t_end");
  run(scene, "parts", {"time.t_end=0.0008"});  // a frame step: its checkpoint is the straight run's
  const auto continued = run(scene, "parts", {}, path("parts", "checkpoint.bin"));
  EXPECT_EQ(continued["steps"], straight["steps"]);
  EXPECT_EQ(continued["steps_this_run"], 600);
  EXPECT_EQ(continued["frames"], straight["frames"]);
  EXPECT_EQ(continued["final"], straight["final"]);
  EXPECT_EQ(continued["front_position_final_m"], straight["front_position_final_m"]);
  EXPECT_EQ(continued["preparation"], straight["preparation"]);
  EXPECT_EQ(file("parts", "timeseries.csv"), file("straight", "timeseries.csv"));
  EXPECT_EQ(file("parts", "checkpoint.bin"), file("straight", "checkpoint.bin"));
}

TEST_F(SimulationTest, CheckpointHoldsTheRestartFormatKeys) {
  // No runout, preparation or fluid probes: their keys still come, at their neutral values.
  const auto plain = run(kBed, "plain", {});
  const io::Checkpoint c = io::read_checkpoint(path("plain", "checkpoint.bin"));
  EXPECT_EQ(c.array("run.observers"), (std::vector<double>{-1.0, 0.0, 0.0, -1.0}));
  EXPECT_EQ(c.integer("run.prep_phase"), 0);
  EXPECT_EQ(c.integer("run.trimmed"), 0);
  EXPECT_TRUE(c.array("probes.stats").empty());
  EXPECT_TRUE(c.int_array("probes.counts").empty());
  EXPECT_EQ(c.integer("run.frames"), plain["frames"].get<std::int64_t>());
  EXPECT_EQ(c.integer("run.field_frames"), 0);
  EXPECT_EQ(c.integer("dem.steps"), plain["steps"].get<std::int64_t>());

  // The runout's watch fills slots 0-2 (it began at the first log row), the preparation slot 3.
  run(std::string(kBed) + kTracked, "tracked", {});
  const io::Checkpoint t = io::read_checkpoint(path("tracked", "checkpoint.bin"));
  const auto& slots = t.array("run.observers");
  ASSERT_EQ(slots.size(), 4u);
  EXPECT_DOUBLE_EQ(slots[0], 4e-5);  // the first log row of the loop: 20 steps of 2e-6 s
  EXPECT_EQ(slots[3], -1.0);          // never at rest: never trimmed
  EXPECT_EQ(t.integer("run.prep_phase"), 0);
}

TEST_F(SimulationTest, NonFiniteNumbersStopTheRunAndKeepTheLastGoodFrame) {
  // A step far beyond the contact time: the grains fly apart within a few rows.
  const auto j = run(kBed, "blowup",
                     {"time.t_end=0.05", "time.dt=2e-4", "output.interval=0.0004", "output.log_interval=0.0002"});
  ASSERT_EQ(j["stopped_by"], "non_finite");
  EXPECT_NE(j["error"].get<std::string>().find("became non-finite"), std::string::npos);
  EXPECT_EQ(j["checkpoint"], "checkpoint.bin (the last good one)");
  const int frames = j["frames"].get<int>();
  ASSERT_GT(frames, 0);
  char name[64];
  std::snprintf(name, sizeof name, "particles_%06d.h5", frames - 1);
  EXPECT_EQ(j["last_good_frame"], name);
  EXPECT_TRUE(fs::exists(path("blowup", name)));
  EXPECT_TRUE(fs::exists(path("blowup", "summary.json")));
}

}  // namespace
}  // namespace shoal::sim
