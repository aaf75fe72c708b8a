#pragma once
// The one strict TOML reader (issue 12): obms, hal/config, hal/boards and rcss
// read their tables through TomlTable, so every config file fails the same
// way. A typo must never fall back to a default silently, so each table
// states all of its keys with only(), and a leftover key is an error.
//
// Messages are one line and name the file, the table and the key:
//   value errors:   "obms.toml: hal.robot.mass_kg: expected a number, got a string"
//   unknown keys:   "obms.toml: [hal.robot] unknown key 'spedd' (known: a, b, c)"
//   missing keys:   "obms.toml: [hal.boards.mcm] missing required key 'device'"
//   syntax errors:  "obms.toml:3:7: <toml++'s description>"
// Keys of the root table have no table part ("rcss.toml: resend_hz: ...",
// "rcss.toml: unknown key 'colour' (known: ...)"); with an empty file name the
// "file: " part is left out (a caller that adds it itself).

#include <concepts>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "common/result.hpp"

namespace common {

/// Where the tables came from: the file named in messages and the error
/// code the caller's users match on ("bad_config" for obms and hal, "config"
/// for rcss, whose exit codes key on it).
struct TomlOrigin {
  std::string file;
  std::string code = "bad_config";
};

/// Bounds for a number; open ends exclude the bound itself.
struct NumberRange {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;

  /// [lo, hi]
  static NumberRange closed(double lo, double hi) noexcept { return {lo, hi, false, false}; }
  /// (lo, hi]
  static NumberRange above_up_to(double lo, double hi) noexcept { return {lo, hi, true, false}; }
  /// (lo, inf)
  static NumberRange above(double lo) noexcept {
    return {lo, std::numeric_limits<double>::infinity(), true, false};
  }
  [[nodiscard]] bool contains(double v) const noexcept {
    return (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  }
  /// "[2, 200]", "(0, 1]", "> 0", ">= 0"
  [[nodiscard]] std::string text() const;
};

/// Parses TOML text; a syntax error is "file:line:column: what".
[[nodiscard]] Result<toml::table> parse_toml(std::string_view text, const TomlOrigin& origin);

/// The typed name of a node for messages: "a string", "an integer", ...
[[nodiscard]] std::string toml_type_name(const toml::node& node);

/// One table being read. An absent table (null) reads as empty, so optional
/// sections need no special case. Getters leave `out` untouched when the
/// key is absent; a present value of the wrong type or out of range is an
/// error naming file, table and key. A TomlTable does not own the table.
class TomlTable {
 public:
  /// `path` is the dotted table name in messages ("" for the root table).
  TomlTable(const toml::table* table, TomlOrigin origin, std::string path);
  TomlTable(const toml::table& table, TomlOrigin origin, std::string path)
      : TomlTable(&table, std::move(origin), std::move(path)) {}

  [[nodiscard]] const std::string& path() const noexcept { return path_; }
  [[nodiscard]] const TomlOrigin& origin() const noexcept { return origin_; }
  /// The table read (null when it was absent).
  [[nodiscard]] const toml::table* raw() const noexcept { return table_; }
  [[nodiscard]] bool contains(std::string_view key) const noexcept;
  /// The node under `key`, or null.
  [[nodiscard]] const toml::node* node(std::string_view key) const noexcept;
  /// "path.key" (or "key" in the root table).
  [[nodiscard]] std::string field(std::string_view key) const;

  /// "file: path.key: what", with the origin's code.
  [[nodiscard]] Error error(std::string_view key, std::string_view what) const;
  /// "file: [path] what": about the table as a whole.
  [[nodiscard]] Error table_error(std::string_view what) const;

  /// Every key present is one of `known`; the first other key is
  /// "file: [path] unknown key 'k' (known: a, b, c)".
  [[nodiscard]] Result<void> only(std::initializer_list<std::string_view> known) const;
  [[nodiscard]] Result<void> only(const std::vector<std::string_view>& known) const;

  /// Absent key = "file: [path] missing required key 'k'"; else nothing.
  [[nodiscard]] Result<void> require(std::string_view key) const;

  [[nodiscard]] Result<void> get(std::string_view key, bool& out) const;
  [[nodiscard]] Result<void> get(std::string_view key, std::string& out) const;
  /// A finite number (integers are numbers) within `range`.
  [[nodiscard]] Result<void> get(std::string_view key, double& out, NumberRange range = {}) const;
  /// An integer within [lo, hi] (by default, what `Int` holds).
  template <std::integral Int>
  [[nodiscard]] Result<void> get(std::string_view key, Int& out, std::int64_t lo = default_lo<Int>(),
                                 std::int64_t hi = default_hi<Int>()) const {
    std::int64_t v = 0;
    if (auto r = get_integer(key, v, lo, hi); !r) return r;
    if (contains(key)) out = static_cast<Int>(v);
    return {};
  }
  /// A string that must be present and non-empty.
  [[nodiscard]] Result<void> get_required(std::string_view key, std::string& out) const;

  /// The sub-table under `key`: absent = an empty reader, not a table = error.
  [[nodiscard]] Result<TomlTable> table(std::string_view key) const;
  /// The array under `key` (null when absent); not an array = error.
  [[nodiscard]] Result<const toml::array*> array(std::string_view key) const;
  /// [[path.key]] tables, named "path.key[i]"; absent = none; anything but
  /// an array of tables = error.
  [[nodiscard]] Result<std::vector<TomlTable>> tables(std::string_view key) const;
  /// Each sub-table of this table in file order (for [boards.<name>]-style
  /// tables whose keys are names); a non-table entry is an error.
  [[nodiscard]] Result<std::vector<std::pair<std::string, TomlTable>>> named_tables() const;

 private:
  template <std::integral Int>
  static constexpr std::int64_t default_lo() {
    return std::is_signed_v<Int> ? static_cast<std::int64_t>(std::numeric_limits<Int>::min()) : 0;
  }
  template <std::integral Int>
  static constexpr std::int64_t default_hi() {
    return std::numeric_limits<Int>::max() > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max())
               ? std::numeric_limits<std::int64_t>::max()
               : static_cast<std::int64_t>(std::numeric_limits<Int>::max());
  }
  [[nodiscard]] Result<void> get_integer(std::string_view key, std::int64_t& out, std::int64_t lo,
                                         std::int64_t hi) const;

  const toml::table* table_;
  TomlOrigin origin_;
  std::string path_;
};

}  // namespace common
