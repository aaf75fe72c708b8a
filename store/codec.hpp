#pragma once
// One Sample <-> one row of the samples table (column order of
// schema::kInsertSampleSql). Arrays (sonars, extra sensors) are stored as
// JSON arrays of numbers in the shortest text that reads back to the same
// double, so a stored sample is bit-exact and still readable with sqlite3's
// json functions.

#include <sqlite3.h>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "common/result.hpp"
#include "store/sample.hpp"

namespace store::codec {

/// Longest text an array of up to 16 doubles can take ("[", 16 x 24 chars, "]").
inline constexpr std::size_t kMaxArrayText = 2 + 16 * 25;

/// Writes `n` doubles as a JSON array into `out` (capacity kMaxArrayText),
/// returns the length. NaN is written as null, infinities as +/-1e999.
std::size_t format_array(const double* values, std::size_t n, char* out) noexcept;

/// Parses a JSON array of numbers written by format_array (or by hand) into
/// at most `capacity` doubles; returns the count or an error naming `field`.
common::Result<std::size_t> parse_array(std::string_view text, double* out, std::size_t capacity,
                                        std::string_view field);

/// Scratch text for the two array columns of one row; must outlive the step.
struct RowText {
  char sonar[kMaxArrayText];
  char extra[kMaxArrayText];
};

/// Binds every column of `s` (an insert prepared from kInsertSampleSql; one
/// prepared for the version-1/2 layout, without the pose, works too).
/// Text is bound without a copy: `sample` and `text` must outlive the step.
/// Never allocates; returns the first non-OK sqlite3_bind_* code.
int bind_sample(sqlite3_stmt* s, std::int64_t session_id, const Sample& sample, RowText& text) noexcept;

/// The column list that read_sample() expects, for SELECT statements on a
/// file of `schema_version` (older files read NULL for newer columns).
[[nodiscard]] std::string sample_columns(int schema_version);

/// Fills `out` from the current row of a SELECT of sample_columns() starting
/// at column `first`; fails on malformed array text or NULL where a value is
/// required, naming the session and tick.
common::Result<void> read_sample(sqlite3_stmt* s, int first, Sample& out);

/// The mode name as a string view (up to the first NUL).
[[nodiscard]] std::string_view mode_view(const ModeName& mode) noexcept;
/// Copies `name` into a ModeName (truncated to 23 characters).
[[nodiscard]] ModeName make_mode(std::string_view name) noexcept;

}  // namespace store::codec
