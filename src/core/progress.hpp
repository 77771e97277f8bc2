// Progress of a long run: a rewritten status line on a terminal, plain
// periodic log lines otherwise (CI logs, nohup, files).
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace shoal::core {

class Progress {
 public:
  /// mode: "auto" (line on a terminal, log lines otherwise), "always", "never".
  Progress(std::string mode, double t_end, std::FILE* stream = stderr);
  /// Reports simulated time t after `steps` steps; cheap to call every step.
  void update(double t, long long steps);
  /// Ends the status line.
  void finish(double t, long long steps, const std::string& reason);
  /// Text appended to every later line (what a run that may stop before t_end waits for).
  void note(std::string text) { note_ = std::move(text); }
  /// Wall seconds left at simulated time t, from the pace since this process began at
  /// t_start after `wall` seconds (a restarted run began at its checkpoint's time, not 0).
  static double eta_seconds(double wall, double t_start, double t, double t_end);

 private:
  using clock = std::chrono::steady_clock;
  void emit(double t, long long steps, bool final_line);
  std::FILE* stream_;
  bool enabled_ = true, terminal_ = false;
  double t_end_;
  clock::time_point start_, last_;
  double interval_s_;
  long long steps_at_start_ = -1;
  double t_at_start_ = 0;
  std::string note_;
};

}  // namespace shoal::core
