#pragma once
// Numeric CSV for the ran command: no header, comma-separated doubles, one
// observation per line. Errors name the file, line and column.

#include <charconv>
#include <cmath>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"

namespace ran_tool {

/// Rows of a numeric CSV file.
struct Table {
  std::vector<double> values;  ///< row-major
  std::size_t columns = 0;     ///< values per row
  std::size_t rows() const noexcept { return columns == 0 ? 0 : values.size() / columns; }
  const double* row(std::size_t r) const noexcept { return values.data() + r * columns; }
};

/// How to read: `exact_columns` (0: any, but the same on every line),
/// `min_columns` (rows must have at least that many), and whether to keep
/// only the first `keep_columns` (0: all). With `unit_range` every kept
/// value must lie in [-1, 1].
struct CsvRules {
  std::size_t exact_columns = 0;
  std::size_t min_columns = 0;
  std::size_t keep_columns = 0;
  bool unit_range = false;
};

inline std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

/// Read the whole file; blank lines are skipped.
inline common::Result<Table> read_csv(const std::string& path, const CsvRules& rules) {
  std::ifstream in(path);
  if (!in) return common::fail("io", path + ": cannot open");
  Table t;
  std::string line;
  std::size_t line_no = 0;
  std::size_t expected = rules.exact_columns;
  std::vector<double> row;
  while (std::getline(in, line)) {
    ++line_no;
    std::string_view rest = trim(line);
    if (rest.empty()) continue;
    const std::string where = path + ":" + std::to_string(line_no) + ": ";
    row.clear();
    while (true) {
      const auto comma = rest.find(',');
      const std::string_view field = trim(rest.substr(0, comma));
      double v = 0;
      const auto r = std::from_chars(field.data(), field.data() + field.size(), v);
      if (field.empty() || r.ec != std::errc() || r.ptr != field.data() + field.size() || !std::isfinite(v)) {
        return common::fail("bad_csv", where + "column " + std::to_string(row.size() + 1) + ": '" +
                                           std::string(field) + "' is not a finite number");
      }
      row.push_back(v);
      if (comma == std::string_view::npos) break;
      rest = rest.substr(comma + 1);
    }
    if (expected != 0 && row.size() != expected) {
      return common::fail("bad_csv", where + "expected " + std::to_string(expected) + " columns, got " +
                                         std::to_string(row.size()));
    }
    if (row.size() < rules.min_columns) {
      return common::fail("bad_csv", where + "expected at least " + std::to_string(rules.min_columns) +
                                         " columns, got " + std::to_string(row.size()));
    }
    if (expected == 0 && rules.keep_columns == 0) expected = row.size();
    const std::size_t keep = rules.keep_columns != 0 ? rules.keep_columns : row.size();
    for (std::size_t c = 0; c < keep && rules.unit_range; ++c) {
      if (row[c] < -1.0 || row[c] > 1.0) {
        return common::fail("bad_csv", where + "column " + std::to_string(c + 1) + ": " + std::to_string(row[c]) +
                                           " is outside [-1, 1] (normalise the data first)");
      }
    }
    t.values.insert(t.values.end(), row.begin(), row.begin() + static_cast<std::ptrdiff_t>(keep));
    t.columns = keep;
  }
  if (in.bad()) return common::fail("io", path + ": read error");
  return t;
}

}  // namespace ran_tool
