// Verification tests can leave their measured numbers behind for the docs: when
// SHOAL_VALIDATION_DIR is set, record() appends rows to <dir>/<table>.csv (header
// written once per file). studies/plot_verification.py turns them into the figures of
// docs/validation.md. Without the variable nothing is written.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "harness/exec_space.hpp"

namespace shoal::test {

inline void record(const std::string& table, const std::string& header, const std::string& row) {
  const char* dir = std::getenv("SHOAL_VALIDATION_DIR");
  if (!dir || !*dir) return;
  const std::string path = std::string(dir) + "/" + table + "_" + ExecSpace::name() + ".csv";
  const bool fresh = !std::ifstream(path).good();
  std::ofstream out(path, std::ios::app);
  if (fresh) out << header << "\n";
  out << row << "\n";
}

/// printf-style row.
template <class... Args>
std::string row(const char* format, Args... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, format, args...);
  return buf;
}

}  // namespace shoal::test
