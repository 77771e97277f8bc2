// The progress line of long runs: simulated time, fraction of t_end, and the note a run
// that may stop before t_end adds (what it waits for), then the reason it stopped.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "core/progress.hpp"

namespace {

std::string read_all(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string text;
  char buf[512];
  while (std::fgets(buf, sizeof buf, f)) text += buf;
  return text;
}

TEST(Progress, LogLinesCarryTheFractionTheNoteAndTheStopReason) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    shoal::core::Progress progress("auto", 2.0, f);  // a file, not a terminal: "[shoal] ..." lines
    progress.note("[pour and settle: KE 3.1e-05 J, at rest below 5e-08 J]");
    progress.finish(0.5, 128, "prepared");
  }
  const std::string text = read_all(f);
  std::fclose(f);
  EXPECT_NE(text.find("[shoal] t = 0.5 s ( 25.0%)  step 128"), std::string::npos) << text;
  EXPECT_NE(text.find("[pour and settle: KE 3.1e-05 J, at rest below 5e-08 J]"), std::string::npos) << text;
  EXPECT_NE(text.find("[shoal] stopped: prepared"), std::string::npos) << text;
}

TEST(Progress, EtaFollowsThePaceSinceThisProcessStarted) {
  using shoal::core::Progress;
  // From t = 0: 10 s for 0.1 s of 1.5 s -> 140 s left.
  EXPECT_NEAR(Progress::eta_seconds(10.0, 0.0, 0.1, 1.5), 140.0, 1e-9);
  // Restarted at t = 1.0 s: 10 s for 0.1 s -> 40 s left (not 10 * 0.4 / 1.1 from the fraction of t_end).
  EXPECT_NEAR(Progress::eta_seconds(10.0, 1.0, 1.1, 1.5), 40.0, 1e-9);
  EXPECT_EQ(Progress::eta_seconds(0.0, 1.0, 1.0, 1.5), 0.0);  // no pace yet
  EXPECT_EQ(Progress::eta_seconds(5.0, 0.0, 1.5, 1.5), 0.0);  // at the end
}

TEST(Progress, NeverModeWritesNothing) {
  std::FILE* f = std::tmpfile();
  ASSERT_NE(f, nullptr);
  {
    shoal::core::Progress progress("never", 1.0, f);
    progress.note("[front 0.1 m]");
    progress.update(0.5, 64);
    progress.finish(1.0, 128, "t_end");
  }
  EXPECT_TRUE(read_all(f).empty());
  std::fclose(f);
}

}  // namespace
