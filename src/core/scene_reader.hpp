// Strict, line-aware reading of TOML scene files.
//
// Every value a scene may hold is read through a Section accessor that states
// its type, default and accepted range. What the accessors never asked for is
// an unknown key and is rejected by SceneReader::reject_unknown_keys(). Every
// default that is used is written back into the table, so the table printed
// after reading is the resolved scene (scene.resolved.toml).
#pragma once

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <toml++/toml.h>

#include "core/scene_error.hpp"

namespace shoal::core {

/// Closed/open interval used to validate a number; the message names it.
struct Range {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  static Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true, false}; }
  static Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false, false}; }
  static Range closed(double a, double b) { return {a, b, false, false}; }
  static Range left_open(double a, double b) { return {a, b, true, false}; }
  static Range any() { return {}; }
  bool contains(double x) const;
  std::string describe() const;
};

class SceneReader;

/// One TOML table of a scene (a [section], a [[array]] entry or a sub-table).
class Section {
 public:
  Section(SceneReader* reader, toml::table* table, std::string path);

  const std::string& path() const { return path_; }
  bool has(const std::string& key) const;
  /// Whether `key` is present and holds a string (a key that takes a word or an array).
  bool holds_string(const std::string& key) const;

  double real(const std::string& key, std::optional<double> fallback, Range range = Range::any());
  /// A length in metres; where the scene declares scene.reference_diameter it
  /// may also be written as a string such as "62.5 d".
  double length(const std::string& key, std::optional<double> fallback,
                Range range = Range::any());
  std::int64_t integer(const std::string& key, std::optional<std::int64_t> fallback,
                       Range range = Range::any());
  bool boolean(const std::string& key, std::optional<bool> fallback);
  std::string string(const std::string& key, std::optional<std::string> fallback,
                     const std::vector<std::string>& allowed = {});
  std::array<double, 3> vec3(const std::string& key, std::optional<std::array<double, 3>> fallback,
                             bool is_length = false, Range range = Range::any());
  std::array<bool, 3> bool3(const std::string& key, std::array<bool, 3> fallback);
  /// A required non-empty array of numbers, each in `range`.
  std::vector<double> reals(const std::string& key, Range range = Range::any());

  /// The sub-table `key`, created empty when absent so that its defaults are recorded.
  Section table(const std::string& key);
  /// The entries of an array of tables ([[key]]); empty when absent.
  std::vector<Section> tables(const std::string& key);

  /// Throws a SceneError located at `key` (or at this section if key is empty).
  [[noreturn]] void fail(const std::string& key, const std::string& what) const;

 private:
  const toml::node* node(const std::string& key) const;
  void mark(const std::string& key);
  /// Metres from "<number> d", or a reason why the text is not such a length.
  bool length_in_diameters(const std::string& text, double& metres, std::string& why) const;
  /// " (did you mean ...?)" for unread keys of this table that look like `key`.
  std::string typo_hint(const std::string& key) const;
  SceneReader* reader_;
  toml::table* table_;
  std::string path_;
};

/// Owns a parsed scene and the bookkeeping of which keys were read.
class SceneReader {
 public:
  /// Parses `file`; a TOML syntax error becomes a SceneError with its line.
  static SceneReader from_file(const std::string& file);
  static SceneReader from_string(const std::string& text, const std::string& file_label);

  /// Applies `section.key=value` (value in TOML syntax; a bare word is taken as a string).
  void apply_override(const std::string& assignment);

  Section root();
  /// Rejects every key in the document that no accessor read.
  void reject_unknown_keys() const;
  /// The scene with every default that was used filled in.
  std::string resolved_toml() const;

  const std::string& file() const { return file_; }
  void set_reference_diameter(double d) { reference_diameter_ = d; }
  std::optional<double> reference_diameter() const { return reference_diameter_; }

  // Used by Section.
  std::string location(const toml::node* node, const std::string& path) const;
  void consumed(const std::string& path) { consumed_.insert(path); }
  bool is_override(const std::string& path) const;

 private:
  SceneReader(std::string file, toml::table table);
  void check_table(const toml::table& t, const std::string& prefix) const;
  std::string file_;
  std::unique_ptr<toml::table> table_;
  std::set<std::string> consumed_;
  std::set<std::string> overridden_;
  std::set<std::string> created_;  // tables that only --set made
  std::optional<double> reference_diameter_;
};

}  // namespace shoal::core
