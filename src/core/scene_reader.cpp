#include "core/scene_reader.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <algorithm>

namespace shoal::core {

namespace {

std::string join(const std::string& prefix, const std::string& key) {
  return prefix.empty() ? key : prefix + "." + key;
}

std::string format_number(double x) {
  std::ostringstream s;
  s.precision(12);
  s << x;
  return s.str();
}

std::string describe_node(const toml::node& n) {
  std::ostringstream s;
  switch (n.type()) {
    case toml::node_type::string: s << "the string \"" << n.as_string()->get() << "\""; break;
    case toml::node_type::integer: s << "the integer " << n.as_integer()->get(); break;
    case toml::node_type::floating_point: s << "the number " << n.as_floating_point()->get(); break;
    case toml::node_type::boolean: s << "the boolean " << (n.as_boolean()->get() ? "true" : "false"); break;
    case toml::node_type::array: s << "an array of " << n.as_array()->size(); break;
    case toml::node_type::table: s << "a table"; break;
    default: s << "a " << n.type(); break;
  }
  return s.str();
}

std::optional<double> as_number(const toml::node& n) {
  if (auto f = n.as_floating_point()) return f->get();
  if (auto i = n.as_integer()) return static_cast<double>(i->get());
  return std::nullopt;
}

}  // namespace

bool Range::contains(double x) const {
  if (std::isnan(x)) return false;
  if (lo_open ? !(x > lo) : !(x >= lo)) return false;
  if (hi_open ? !(x < hi) : !(x <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return std::string(lo_open ? "(" : "[") + format_number(lo) + ", " + format_number(hi) +
           (hi_open ? ")" : "]");
  if (has_lo) return std::string(lo_open ? "> " : ">= ") + format_number(lo);
  if (has_hi) return std::string(hi_open ? "< " : "<= ") + format_number(hi);
  return "any finite value";
}

// ---------------------------------------------------------------- Section

namespace {
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}
}  // namespace

std::string Section::typo_hint(const std::string& key) const {
  std::string hint;
  for (const auto& [k, v] : *table_) {
    const std::string other(k.str());
    if (other != key && edit_distance(other, key) <= 2)
      hint += (hint.empty() ? "; a typo? unknown key at " : "; and at ") +
              reader_->location(&v, join(path_, other));
  }
  return hint;
}

Section::Section(SceneReader* reader, toml::table* table, std::string path)
    : reader_(reader), table_(table), path_(std::move(path)) {}

bool Section::has(const std::string& key) const { return table_->contains(key); }

const toml::node* Section::node(const std::string& key) const { return table_->get(key); }

void Section::mark(const std::string& key) { reader_->consumed(join(path_, key)); }

void Section::fail(const std::string& key, const std::string& what) const {
  const toml::node* n = key.empty() ? nullptr : node(key);
  const std::string where =
      reader_->location(n ? n : table_, key.empty() ? path_ : join(path_, key));
  throw SceneError("shoal::scene: " + where + ": " + what);
}

double Section::real(const std::string& key, std::optional<double> fallback, Range range) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) {
    if (!fallback)
      fail(key, "missing required number (expected " + range.describe() + ")" + typo_hint(key));
    table_->insert_or_assign(key, *fallback);
    return *fallback;
  }
  auto x = as_number(*n);
  if (!x) fail(key, "expected a number " + range.describe() + ", got " + describe_node(*n));
  if (!std::isfinite(*x) || !range.contains(*x))
    fail(key, "expected a number " + range.describe() + ", got " + format_number(*x));
  return *x;
}

bool Section::length_in_diameters(const std::string& text, double& metres, std::string& why) const {
  char* end = nullptr;
  const double value = std::strtod(text.c_str(), &end);
  std::string unit(end ? end : "");
  unit.erase(0, unit.find_first_not_of(' '));
  if (end == text.c_str() || unit != "d") {
    why = "expected a length in metres or a string \"<number> d\" (grain diameters), got the string \"" +
          text + "\"";
    return false;
  }
  if (!reader_->reference_diameter()) {
    why = "a length in grain diameters (\"" + text + "\") needs scene.reference_diameter to be set";
    return false;
  }
  metres = value * *reader_->reference_diameter();
  return true;
}

double Section::length(const std::string& key, std::optional<double> fallback, Range range) {
  const toml::node* n = node(key);
  if (n && n->is_string()) {
    mark(key);
    double metres = 0;
    std::string why;
    if (!length_in_diameters(n->as_string()->get(), metres, why)) fail(key, why);
    if (!std::isfinite(metres) || !range.contains(metres))
      fail(key, "expected a length " + range.describe() + " m, got " + format_number(metres) + " m");
    return metres;
  }
  return real(key, fallback, range);
}

std::int64_t Section::integer(const std::string& key, std::optional<std::int64_t> fallback,
                              Range range) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) {
    if (!fallback)
      fail(key, "missing required integer (expected " + range.describe() + ")" + typo_hint(key));
    table_->insert_or_assign(key, *fallback);
    return *fallback;
  }
  auto i = n->as_integer();
  if (!i) fail(key, "expected an integer " + range.describe() + ", got " + describe_node(*n));
  if (!range.contains(static_cast<double>(i->get())))
    fail(key, "expected an integer " + range.describe() + ", got " + std::to_string(i->get()));
  return i->get();
}

bool Section::boolean(const std::string& key, std::optional<bool> fallback) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) {
    if (!fallback) fail(key, "missing required boolean (true or false)" + typo_hint(key));
    table_->insert_or_assign(key, *fallback);
    return *fallback;
  }
  auto b = n->as_boolean();
  if (!b) fail(key, "expected true or false, got " + describe_node(*n));
  return b->get();
}

bool Section::holds_string(const std::string& key) const {
  const toml::node* n = node(key);
  return n && n->is_string();
}

std::string Section::string(const std::string& key, std::optional<std::string> fallback,
                            const std::vector<std::string>& allowed) {
  mark(key);
  std::string choices;
  for (const auto& a : allowed) choices += (choices.empty() ? "\"" : ", \"") + a + "\"";
  const toml::node* n = node(key);
  if (!n) {
    if (!fallback)
      fail(key, "missing required string" + (choices.empty() ? "" : " (one of " + choices + ")") +
                    typo_hint(key));
    table_->insert_or_assign(key, *fallback);
    return *fallback;
  }
  auto s = n->as_string();
  if (!s)
    fail(key, "expected a string" + (choices.empty() ? "" : " (one of " + choices + ")") +
                  ", got " + describe_node(*n));
  const std::string value = s->get();
  if (!allowed.empty()) {
    bool ok = false;
    for (const auto& a : allowed) ok = ok || a == value;
    if (!ok) fail(key, "expected one of " + choices + ", got \"" + value + "\"");
  }
  return value;
}

std::array<double, 3> Section::vec3(const std::string& key,
                                    std::optional<std::array<double, 3>> fallback, bool is_length,
                                    Range range) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) {
    if (!fallback) fail(key, "missing required array of 3 numbers" + typo_hint(key));
    toml::array a;
    for (double x : *fallback) a.push_back(x);
    table_->insert_or_assign(key, std::move(a));
    return *fallback;
  }
  auto a = n->as_array();
  if (!a || a->size() != 3)
    fail(key, std::string("expected an array of 3 ") + (is_length ? "lengths" : "numbers") +
                  ", got " + describe_node(*n));
  std::array<double, 3> out{};
  for (int c = 0; c < 3; ++c) {
    const toml::node& e = *a->get(static_cast<std::size_t>(c));
    std::optional<double> x = as_number(e);
    if (!x && is_length && e.is_string()) {
      double metres = 0;
      std::string why;
      if (!length_in_diameters(e.as_string()->get(), metres, why))
        fail(key, "component " + std::to_string(c) + ": " + why);
      x = metres;
    }
    if (!x) fail(key, "component " + std::to_string(c) + ": expected a number, got " + describe_node(e));
    if (!std::isfinite(*x) || !range.contains(*x))
      fail(key, "component " + std::to_string(c) + ": expected " + range.describe() + ", got " +
                    format_number(*x));
    out[static_cast<std::size_t>(c)] = *x;
  }
  return out;
}

std::vector<double> Section::reals(const std::string& key, Range range) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) fail(key, "missing required array of numbers" + typo_hint(key));
  auto a = n->as_array();
  if (!a || a->empty()) fail(key, "expected a non-empty array of numbers, got " + describe_node(*n));
  std::vector<double> out;
  for (std::size_t c = 0; c < a->size(); ++c) {
    const std::optional<double> x = as_number(*a->get(c));
    if (!x) fail(key, "element " + std::to_string(c) + ": expected a number, got " + describe_node(*a->get(c)));
    if (!std::isfinite(*x) || !range.contains(*x))
      fail(key, "element " + std::to_string(c) + ": expected " + range.describe() + ", got " + format_number(*x));
    out.push_back(*x);
  }
  return out;
}

std::array<bool, 3> Section::bool3(const std::string& key, std::array<bool, 3> fallback) {
  mark(key);
  const toml::node* n = node(key);
  if (!n) {
    toml::array a;
    for (bool x : fallback) a.push_back(x);
    table_->insert_or_assign(key, std::move(a));
    return fallback;
  }
  auto a = n->as_array();
  if (!a || a->size() != 3) fail(key, "expected an array of 3 booleans, got " + describe_node(*n));
  std::array<bool, 3> out{};
  for (std::size_t c = 0; c < 3; ++c) {
    auto b = a->get(c)->as_boolean();
    if (!b) fail(key, "component " + std::to_string(c) + ": expected true or false");
    out[c] = b->get();
  }
  return out;
}

Section Section::table(const std::string& key) {
  mark(key);
  const toml::node* n = node(key);
  if (n && !n->is_table()) fail(key, "expected a table [" + join(path_, key) + "], got " + describe_node(*n));
  if (!n) table_->insert(key, toml::table{});
  return Section(reader_, table_->get(key)->as_table(), join(path_, key));
}

std::vector<Section> Section::tables(const std::string& key) {
  mark(key);
  std::vector<Section> out;
  toml::node* n = table_->get(key);
  if (!n) return out;
  auto a = n->as_array();
  if (!a || !a->is_array_of_tables())
    fail(key, "expected an array of tables [[" + join(path_, key) + "]], got " + describe_node(*n));
  for (std::size_t i = 0; i < a->size(); ++i) {
    const std::string p = join(path_, key) + "[" + std::to_string(i) + "]";
    reader_->consumed(p);
    out.emplace_back(reader_, a->get(i)->as_table(), p);
  }
  return out;
}

// ---------------------------------------------------------------- SceneReader

SceneReader::SceneReader(std::string file, toml::table table)
    : file_(std::move(file)), table_(std::make_unique<toml::table>(std::move(table))) {}

SceneReader SceneReader::from_file(const std::string& file) {
  try {
    return SceneReader(file, toml::parse_file(file));
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    if (b.line == 0)
      throw SceneError("shoal::scene: " + file + ": cannot read scene: " + std::string(e.description()));
    throw SceneError("shoal::scene: " + file + ":" + std::to_string(b.line) +
                     ": TOML syntax error: " + std::string(e.description()));
  }
}

SceneReader SceneReader::from_string(const std::string& text, const std::string& file_label) {
  try {
    return SceneReader(file_label, toml::parse(text, file_label));
  } catch (const toml::parse_error& e) {
    throw SceneError("shoal::scene: " + file_label + ":" + std::to_string(e.source().begin.line) +
                     ": TOML syntax error: " + std::string(e.description()));
  }
}

Section SceneReader::root() { return Section(this, table_.get(), ""); }

bool SceneReader::is_override(const std::string& path) const {
  // The key itself, or a table that exists only because --set created it.
  for (const auto& o : overridden_)
    if (o == path || (o.size() > path.size() && o.compare(0, path.size(), path) == 0 && o[path.size()] == '.'))
      return o == path || created_.count(path) > 0;
  return false;
}

std::string SceneReader::location(const toml::node* node, const std::string& path) const {
  std::string where = file_;
  if (is_override(path)) {
    std::string full = path;
    for (const auto& o : overridden_)
      if (o.compare(0, path.size(), path) == 0) full = o;
    where += " (--set " + full + ")";
  } else if (node && node->source().begin.line > 0) {
    where += ":" + std::to_string(node->source().begin.line);
  }
  if (!path.empty()) where += ": key '" + path + "'";
  return where;
}

void SceneReader::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw SceneError("shoal::scene: --set '" + assignment + "': expected section.key=value");
  const std::string path = assignment.substr(0, eq);
  const std::string value_text = assignment.substr(eq + 1);

  // Value: TOML syntax if it parses, otherwise a bare string (--set output.dir=runs/a).
  toml::table parsed;
  try {
    parsed = toml::parse("v = " + value_text);
  } catch (const toml::parse_error&) {
    parsed.insert("v", value_text);
  }

  toml::table* t = table_.get();
  std::string normalized;
  std::size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    std::string seg = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    if (seg.empty()) throw SceneError("shoal::scene: --set '" + assignment + "': empty key segment");
    std::optional<std::size_t> index;
    if (const auto br = seg.find('['); br != std::string::npos && seg.back() == ']') {
      const std::string digits = seg.substr(br + 1, seg.size() - br - 2);
      if (digits.empty() || digits.size() > 6 || digits.find_first_not_of("0123456789") != std::string::npos)
        throw SceneError("shoal::scene: --set '" + assignment + "': '" + seg +
                         "': expected an index such as wall[0]");
      index = std::stoul(digits);
      seg = seg.substr(0, br);
    }
    normalized += (normalized.empty() ? "" : ".") + seg;
    if (dot == std::string::npos) {
      if (index) throw SceneError("shoal::scene: --set '" + assignment + "': cannot index a value");
      t->insert_or_assign(seg, *parsed.get("v"));
      overridden_.insert(normalized);
      return;
    }
    toml::node* next = t->get(seg);
    if (!next) {
      t->insert(seg, toml::table{});
      next = t->get(seg);
      created_.insert(normalized);
    }
    if (index) {
      auto a = next->as_array();
      if (!a || *index >= a->size() || !a->get(*index)->is_table())
        throw SceneError("shoal::scene: --set '" + assignment + "': no table " + normalized + "[" +
                         std::to_string(*index) + "] in the scene");
      normalized += "[" + std::to_string(*index) + "]";
      next = a->get(*index);
    }
    if (!next->is_table())
      throw SceneError("shoal::scene: --set '" + assignment + "': " + normalized + " is not a table");
    t = next->as_table();
    start = dot + 1;
  }
}

void SceneReader::check_table(const toml::table& t, const std::string& prefix) const {
  for (const auto& [k, v] : t) {
    const std::string path = join(prefix, std::string(k.str()));
    if (!consumed_.count(path)) {
      throw SceneError("shoal::scene: " + location(&v, path) + ": unknown key" +
                       " (see docs/user-guide.md for the keys of each section)");
    }
    if (auto sub = v.as_table()) check_table(*sub, path);
    if (auto arr = v.as_array(); arr && arr->is_array_of_tables())
      for (std::size_t i = 0; i < arr->size(); ++i)
        check_table(*arr->get(i)->as_table(), path + "[" + std::to_string(i) + "]");
  }
}

void SceneReader::reject_unknown_keys() const { check_table(*table_, ""); }

std::string SceneReader::resolved_toml() const {
  std::ostringstream s;
  s << "# Resolved by shoal: every key as run, defaults filled in, lengths in metres\n";
  s << "# (values written as \"N d\" in the scene are kept as written).\n";
  s << toml::toml_formatter(*table_);
  s << "\n";
  return s.str();
}

}  // namespace shoal::core
