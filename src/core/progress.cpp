#include "core/progress.hpp"

#include <unistd.h>

#include <cmath>

namespace shoal::core {

Progress::Progress(std::string mode, double t_end, std::FILE* stream)
    : stream_(stream), t_end_(t_end), start_(clock::now()), last_(start_) {
  terminal_ = isatty(fileno(stream_)) != 0;
  enabled_ = mode != "never";
  if (mode == "always") terminal_ = true;
  interval_s_ = terminal_ ? 0.5 : 10.0;
}

void Progress::update(double t, long long steps) {
  if (!enabled_) return;
  if (steps_at_start_ < 0) {
    steps_at_start_ = steps;
    t_at_start_ = t;
  }
  if ((steps & 63) != 0) return;  // keep the clock off the hot path
  const auto now = clock::now();
  if (std::chrono::duration<double>(now - last_).count() < interval_s_) return;
  last_ = now;
  emit(t, steps, false);
}

void Progress::emit(double t, long long steps, bool final_line) {
  const double wall = std::chrono::duration<double>(clock::now() - start_).count();
  const double rate = wall > 0 ? static_cast<double>(steps - std::max(0LL, steps_at_start_)) / wall : 0;
  const double fraction = t_end_ > 0 ? std::min(1.0, t / t_end_) : 1.0;
  const double eta = eta_seconds(wall, t_at_start_, t, t_end_);
  char line[256];
  std::snprintf(line, sizeof line, "t = %.4g s (%5.1f%%)  step %lld  %.3g steps/s  elapsed %.0f s  ETA %.0f s",
                t, 100 * fraction, steps, rate, wall, final_line ? 0.0 : eta);
  const std::string text = note_.empty() ? std::string(line) : std::string(line) + "  " + note_;
  if (terminal_) {
    std::fprintf(stream_, "\r%-100s%s", text.c_str(), final_line ? "\n" : "");
  } else {
    std::fprintf(stream_, "[shoal] %s\n", text.c_str());
  }
  std::fflush(stream_);
}

double Progress::eta_seconds(double wall, double t_start, double t, double t_end) {
  const double done = t - t_start;
  if (!(done > 0) || !(t_end > t)) return 0;
  return wall * (t_end - t) / done;
}

void Progress::finish(double t, long long steps, const std::string& reason) {
  if (!enabled_) return;
  emit(t, steps, true);
  std::fprintf(stream_, "[shoal] stopped: %s\n", reason.c_str());
}

}  // namespace shoal::core
