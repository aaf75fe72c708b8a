#pragma once
// Export of one session's samples as CSV: one header row of column names
// with their units in brackets ("sonar_3_m" style names say the unit too),
// then one row per sample in tick order. Absent values are empty cells.
// Numbers are written in the shortest text that reads back to the same
// double, so an export loses nothing.

#include <cstdint>
#include <ostream>
#include <string>

#include "common/result.hpp"
#include "store/store.hpp"

namespace store {

/// Writes session `id` of the database at `path` to `out`; returns the
/// number of rows written. The sonar and extra columns are as many as the
/// session's widest sample.
common::Result<std::uint64_t> export_csv(const std::string& path, SessionId id, std::ostream& out);

/// Writes the episodes of session `id` (schema 4, SCHEMA.md table
/// `episodes`) to `out`, one row each in start order, columns named as the
/// table's; returns the number of rows. Text cells are quoted, with `""`
/// for a quote inside.
common::Result<std::uint64_t> export_episodes_csv(const std::string& path, SessionId id, std::ostream& out);

}  // namespace store
