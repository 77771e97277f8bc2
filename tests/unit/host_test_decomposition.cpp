// The decomposition's geometry and balance rule (parallel/decomposition.hpp): the grid a
// [parallel] layout gives, the errors a bad layout raises, balanced cut planes for a column
// that fills the first quarter of its domain, and the imbalance a run reports.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/scene.hpp"
#include "core/scene_error.hpp"
#include "parallel/decomposition.hpp"

namespace shoal::parallel {
namespace {

// A 40 d x 10 d x 4 d box of 1 mm grains (diameter_std 0.1, truncation 2: largest 1.2 mm).
const char* kBox = R"(
[scene]
name = "decomposition_box"
reference_diameter = 1e-3
[domain]
lo = [0.0, 0.0, 0.0]
hi = ["40 d", "10 d", "4 d"]
[particles]
count = 10
diameter = "1 d"
diameter_std = 0.1
[particles.material]
youngs_modulus = 1.0e7
[neighbors]
skin = "0.2 d"
[time]
t_end = 0.001
)";

core::Scene box(const std::vector<std::string>& overrides = {}) {
  return core::load_scene_text(kBox, "decomposition_box.toml", overrides);
}

TEST(Decomposition, AutoLayoutSlicesTheLongestAxis) {
  const RankGrid g = choose_grid(box(), 4);
  EXPECT_EQ(g.dims[0], 4);
  EXPECT_EQ(g.dims[1], 1);
  EXPECT_EQ(g.dims[2], 1);
  for (int r = 0; r < 4; ++r) EXPECT_EQ(g.rank_of(g.coords(r)), r);
}

TEST(Decomposition, GivenLayoutMustMatchTheProcessCount) {
  const RankGrid g = choose_grid(box({"parallel.ranks=[2, 2, 1]"}), 4);
  EXPECT_EQ(g.size(), 4);
  EXPECT_EQ(g.coords(3), (std::array<int, 3>{1, 1, 0}));
  try {
    choose_grid(box({"parallel.ranks=[3, 1, 1]"}), 2);
    FAIL() << "a 3-process layout on 2 processes was accepted";
  } catch (const core::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("parallel.ranks"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("mpirun"), std::string::npos) << e.what();
  }
}

TEST(Decomposition, BoxesThinnerThanOneGhostLayerAreRefused) {
  // Along z, 4 d: 1.2 mm + 2 x 0.2 mm = 1.6 mm ghost layer; 3 boxes of 1.33 mm are too thin,
  // 2 are not.
  EXPECT_NO_THROW(choose_grid(box({"parallel.ranks=[1, 1, 2]"}), 2));
  EXPECT_THROW(choose_grid(box({"parallel.ranks=[1, 1, 3]"}), 3), core::SceneError);
  // "auto" on 40 d along x: 24 slabs of 1.67 mm fit, 26 of 1.54 mm do not.
  EXPECT_NO_THROW(choose_grid(box(), 24));
  EXPECT_THROW(choose_grid(box(), 26), core::SceneError);
}

TEST(Decomposition, AdjacentProcessesAreTheBlockAroundABoxWrappingWherePeriodic) {
  RankGrid g;
  g.dims = {4, 3, 1};
  // Process 0 at (0, 0): walls on every side, its 2 x 2 corner block.
  EXPECT_EQ(adjacent_processes(g, 0, {false, false, false}), (std::vector<int>{0, 1, 4, 5}));
  // Periodic x: the block wraps to column 3 (processes 3 and 7).
  EXPECT_EQ(adjacent_processes(g, 0, {true, false, false}), (std::vector<int>{0, 1, 3, 4, 5, 7}));
  // An inner box (1, 1): all 9 of its 3 x 3 block; z has one box, periodic or not.
  EXPECT_EQ(adjacent_processes(g, 5, {false, false, true}), (std::vector<int>{0, 1, 2, 4, 5, 6, 8, 9, 10}));
  // Two boxes along a periodic axis: the left and right neighbour are the same process.
  RankGrid two;
  two.dims = {2, 1, 1};
  EXPECT_EQ(adjacent_processes(two, 1, {true, false, false}), (std::vector<int>{0, 1}));
  EXPECT_EQ(adjacent_processes(RankGrid{}, 0, {true, true, true}), (std::vector<int>{0}));
}

TEST(Decomposition, BadRanksValuesAreSceneErrors) {
  EXPECT_NO_THROW(box());
  for (const char* bad : {"parallel.ranks=[2, 1]", "parallel.ranks=[1.5, 1, 1]", "parallel.ranks=[0, 1, 1]",
                          "parallel.ranks=\"even\"", "parallel.rebalance_threshold=0.9"}) {
    try {
      box({bad});
      ADD_FAILURE() << bad << " was accepted";
    } catch (const core::SceneError& e) {
      EXPECT_NE(std::string(e.what()).find("'parallel."), std::string::npos) << bad << ": " << e.what();
    }
  }
}

TEST(Decomposition, CutsSplitAColumnInTheFirstQuarterEvenly) {
  // 100 bins over [0, 4): grains uniform over the first 25 bins (x < 1), none beyond. Four
  // slabs must each hold a quarter: cuts at 0.25, 0.5, 0.75 (exact for a uniform histogram).
  std::vector<double> h(100, 0.0);
  for (int b = 0; b < 25; ++b) h[std::size_t(b)] = 40.0;
  const auto cuts = balanced_cuts(h, 0.0, 4.0, 4, 0.0);
  ASSERT_EQ(cuts.size(), 5u);
  EXPECT_DOUBLE_EQ(cuts[0], 0.0);
  EXPECT_NEAR(cuts[1], 0.25, 1e-12);
  EXPECT_NEAR(cuts[2], 0.50, 1e-12);
  EXPECT_NEAR(cuts[3], 0.75, 1e-12);
  EXPECT_DOUBLE_EQ(cuts[4], 4.0);
  // 1000 grains spread evenly over [0, 1) and binned as above: each slab holds 250 of them.
  std::vector<double> points(1000);
  for (int k = 0; k < 1000; ++k) points[std::size_t(k)] = (k + 0.5) / 1000.0;
  std::vector<std::int64_t> counts(4, 0);
  for (double x : points) {
    int s = 0;
    while (s < 3 && x >= cuts[std::size_t(s) + 1]) ++s;
    ++counts[std::size_t(s)];
  }
  EXPECT_DOUBLE_EQ(imbalance(counts), 1.0);
  // A static uniform split of the same grains: everything on the first process.
  EXPECT_DOUBLE_EQ(imbalance({1000, 0, 0, 0}), 4.0);
}

TEST(Decomposition, CutsKeepTheThinnestSlabWhereTheSpanAllows) {
  // Every grain in the first bin: balanced cuts would all sit inside it; a minimum width of
  // 0.5 spreads them to 0.5, 1.0, 1.5 (the last slab takes the rest).
  std::vector<double> h(100, 0.0);
  h[0] = 1000;
  const auto cuts = balanced_cuts(h, 0.0, 4.0, 4, 0.5);
  EXPECT_NEAR(cuts[1], 0.5, 1e-12);
  EXPECT_NEAR(cuts[2], 1.0, 1e-12);
  EXPECT_NEAR(cuts[3], 1.5, 1e-12);
  // An empty histogram: equal slabs.
  const auto even = balanced_cuts(std::vector<double>(10, 0.0), 0.0, 4.0, 4, 0.0);
  EXPECT_NEAR(even[1], 1.0, 1e-12);
  EXPECT_NEAR(even[3], 3.0, 1e-12);
}

}  // namespace
}  // namespace shoal::parallel
