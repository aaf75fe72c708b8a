#include "common/toml_reader.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace common {

namespace {

std::string number_text(double v) {
  std::ostringstream out;
  out << v;
  return out.str();
}

std::string prefix_of(const TomlOrigin& origin) { return origin.file.empty() ? std::string() : origin.file + ": "; }

}  // namespace

std::string NumberRange::text() const {
  const bool no_hi = std::isinf(hi) && hi > 0;
  const bool no_lo = std::isinf(lo) && lo < 0;
  if (no_hi && no_lo) return "any number";
  if (no_hi) return (lo_open ? "> " : ">= ") + number_text(lo);
  if (no_lo) return (hi_open ? "< " : "<= ") + number_text(hi);
  return (lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
}

Result<toml::table> parse_toml(std::string_view text, const TomlOrigin& origin) {
  try {
    return toml::parse(text, origin.file);
  } catch (const toml::parse_error& e) {
    std::ostringstream out;
    out << origin.file << ":" << e.source().begin.line << ":" << e.source().begin.column << ": " << e.description();
    return fail(origin.code, out.str());
  }
}

std::string toml_type_name(const toml::node& n) {
  switch (n.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

TomlTable::TomlTable(const toml::table* table, TomlOrigin origin, std::string path)
    : table_(table), origin_(std::move(origin)), path_(std::move(path)) {}

bool TomlTable::contains(std::string_view key) const noexcept { return node(key) != nullptr; }

const toml::node* TomlTable::node(std::string_view key) const noexcept {
  return table_ == nullptr ? nullptr : table_->get(key);
}

std::string TomlTable::field(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

Error TomlTable::error(std::string_view key, std::string_view what) const {
  return fail(origin_.code, prefix_of(origin_) + field(key) + ": " + std::string(what));
}

Error TomlTable::table_error(std::string_view what) const {
  std::string where = prefix_of(origin_);
  if (!path_.empty()) where += "[" + path_ + "] ";
  return fail(origin_.code, where + std::string(what));
}

Result<void> TomlTable::only(std::initializer_list<std::string_view> known) const {
  return only(std::vector<std::string_view>(known));
}

Result<void> TomlTable::only(const std::vector<std::string_view>& known) const {
  if (table_ == nullptr) return {};
  for (const auto& [key, value] : *table_) {
    if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
    std::string list;
    for (const auto k : known) list += (list.empty() ? "" : ", ") + std::string(k);
    return table_error("unknown key '" + std::string(key.str()) + "' (known: " + list + ")");
  }
  return {};
}

Result<void> TomlTable::require(std::string_view key) const {
  if (contains(key)) return {};
  return table_error("missing required key '" + std::string(key) + "'");
}

Result<void> TomlTable::get(std::string_view key, bool& out) const {
  const toml::node* n = node(key);
  if (n == nullptr) return {};
  if (!n->is_boolean()) return error(key, "expected true or false, got " + toml_type_name(*n));
  out = n->value<bool>().value_or(out);
  return {};
}

Result<void> TomlTable::get(std::string_view key, std::string& out) const {
  const toml::node* n = node(key);
  if (n == nullptr) return {};
  if (!n->is_string()) return error(key, "expected a string, got " + toml_type_name(*n));
  out = n->value<std::string>().value_or(std::string());
  return {};
}

Result<void> TomlTable::get_required(std::string_view key, std::string& out) const {
  if (auto r = require(key); !r) return r;
  std::string v;
  if (auto r = get(key, v); !r) return r;
  if (v.empty()) return error(key, "must not be empty");
  out = std::move(v);
  return {};
}

Result<void> TomlTable::get(std::string_view key, double& out, NumberRange range) const {
  const toml::node* n = node(key);
  if (n == nullptr) return {};
  if (!n->is_number()) return error(key, "expected a number, got " + toml_type_name(*n));
  const double v = n->value<double>().value_or(std::numeric_limits<double>::quiet_NaN());
  if (!std::isfinite(v)) return error(key, "number is not finite");
  if (!range.contains(v)) {
    const std::string bounds = range.text();
    const bool interval = bounds.front() == '[' || bounds.front() == '(';
    return error(key, std::string("must be ") + (interval ? "in " : "") + bounds + ", got " + number_text(v));
  }
  out = v;
  return {};
}

Result<void> TomlTable::get_integer(std::string_view key, std::int64_t& out, std::int64_t lo, std::int64_t hi) const {
  const toml::node* n = node(key);
  if (n == nullptr) return {};
  if (!n->is_integer()) return error(key, "expected an integer, got " + toml_type_name(*n));
  const std::int64_t v = n->value<std::int64_t>().value_or(0);
  if (v < lo || v > hi) {
    return error(key, "expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi) + ", got " +
                          std::to_string(v));
  }
  out = v;
  return {};
}

Result<TomlTable> TomlTable::table(std::string_view key) const {
  const toml::node* n = node(key);
  if (n == nullptr) return TomlTable(nullptr, origin_, field(key));
  const toml::table* t = n->as_table();
  if (t == nullptr) return error(key, "expected a table, got " + toml_type_name(*n));
  return TomlTable(t, origin_, field(key));
}

Result<const toml::array*> TomlTable::array(std::string_view key) const {
  const toml::node* n = node(key);
  if (n == nullptr) return static_cast<const toml::array*>(nullptr);
  const toml::array* a = n->as_array();
  if (a == nullptr) return error(key, "expected an array, got " + toml_type_name(*n));
  return a;
}

Result<std::vector<TomlTable>> TomlTable::tables(std::string_view key) const {
  std::vector<TomlTable> out;
  const toml::node* n = node(key);
  if (n == nullptr) return out;
  const toml::array* a = n->as_array();
  if (a == nullptr || !a->is_array_of_tables()) return error(key, "expected [[" + field(key) + "]] tables");
  for (std::size_t i = 0; i < a->size(); ++i) {
    out.emplace_back((*a)[i].as_table(), origin_, field(key) + "[" + std::to_string(i) + "]");
  }
  return out;
}

Result<std::vector<std::pair<std::string, TomlTable>>> TomlTable::named_tables() const {
  std::vector<std::pair<std::string, TomlTable>> out;
  if (table_ == nullptr) return out;
  for (const auto& [key, value] : *table_) {
    const toml::table* t = value.as_table();
    if (t == nullptr) return error(key.str(), "expected a table, got " + toml_type_name(value));
    out.emplace_back(std::string(key.str()), TomlTable(t, origin_, field(key.str())));
  }
  return out;
}

}  // namespace common
