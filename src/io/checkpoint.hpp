// Restart files: named arrays of doubles and 64-bit integers in one binary file,
// written atomically (a crash never leaves a torn checkpoint). The layout is
// internal to shoal: a checkpoint restarts the build and scene that wrote it.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace shoal::io {

struct Checkpoint {
  std::map<std::string, std::vector<double>> reals;
  std::map<std::string, std::vector<std::int64_t>> ints;

  void set(const std::string& key, double v) { reals[key] = {v}; }
  void set_int(const std::string& key, std::int64_t v) { ints[key] = {v}; }
  bool has(const std::string& key) const { return reals.count(key) || ints.count(key); }
  /// The array `key`; throws std::runtime_error naming it when absent.
  const std::vector<double>& array(const std::string& key) const;
  const std::vector<std::int64_t>& int_array(const std::string& key) const;
  double real(const std::string& key) const { return array(key).at(0); }
  std::int64_t integer(const std::string& key) const { return int_array(key).at(0); }
};

void write_checkpoint(const std::string& path, const Checkpoint& c);
Checkpoint read_checkpoint(const std::string& path);

}  // namespace shoal::io
