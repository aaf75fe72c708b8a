#pragma once
// A thin RAII layer over the SQLite3 C API: one owner per connection and per
// prepared statement, and every failure turned into a common::Error that names
// the database file and says what is wrong in words a person can act on.

#include <sqlite3.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>

#include "common/result.hpp"

namespace store::sql {

/// Closes a connection (sqlite3_close_v2 also finalizes late statements).
struct DbCloser {
  void operator()(sqlite3* db) const noexcept { sqlite3_close_v2(db); }
};
/// Finalizes a prepared statement.
struct StmtFinalizer {
  void operator()(sqlite3_stmt* s) const noexcept { sqlite3_finalize(s); }
};

using DbHandle = std::unique_ptr<sqlite3, DbCloser>;
using StmtHandle = std::unique_ptr<sqlite3_stmt, StmtFinalizer>;

/// How a connection is opened.
enum class OpenMode : std::uint8_t {
  read_write_create,  ///< the Store: create the file when missing
  read_write,         ///< tools that change an existing file (migrations)
  read_only,          ///< readers: list, export, replay, check
};

/// Maps an SQLite result code to a stable error code: "db_locked",
/// "db_readonly", "db_full", "db_corrupt", "db_cantopen", "db_io", "db_error".
[[nodiscard]] const char* error_code_for(int sqlite_rc) noexcept;

/// True for the codes of the database file itself: error_code_for()'s, and
/// "db_version" (a file of another schema). The daemon reports them as a
/// store fault, whatever the operation was.
[[nodiscard]] bool is_database_error(const common::Error& e) noexcept;

/// Builds the Error for a failed call: code from error_code_for(rc), message
/// "<path>: <what>: <sqlite message> (<hint>)".
[[nodiscard]] common::Error make_error(sqlite3* db, const std::string& path, int rc, std::string_view what);

/// A connection plus the path it was opened from (for error messages).
class Connection {
 public:
  /// Opens `path`; fails with a clear error when the file cannot be opened,
  /// is not a database, or is read-only while write access was asked for.
  static common::Result<Connection> open(const std::string& path, OpenMode mode, int busy_timeout_ms);

  Connection(Connection&&) noexcept = default;
  Connection& operator=(Connection&&) noexcept = default;
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection() = default;

  /// Runs one or more SQL statements that return no rows of interest.
  common::Result<void> exec(std::string_view sql, std::string_view what);
  /// Prepares one statement for reuse.
  common::Result<StmtHandle> prepare(std::string_view sql);
  /// Runs a statement that yields one integer (e.g. a PRAGMA).
  common::Result<std::int64_t> query_int(std::string_view sql);
  /// Runs a statement that yields one text value.
  common::Result<std::string> query_text(std::string_view sql);
  /// Builds the Error for a failed call on this connection.
  [[nodiscard]] common::Error error(int rc, std::string_view what) const;

  /// The raw handle, for binding and stepping.
  [[nodiscard]] sqlite3* get() const noexcept { return db_.get(); }
  /// The file this connection was opened from.
  [[nodiscard]] const std::string& path() const noexcept { return path_; }

 private:
  Connection(DbHandle db, std::string path) : db_(std::move(db)), path_(std::move(path)) {}
  DbHandle db_;
  std::string path_;
};

/// Reads column `col` as text (empty when NULL).
[[nodiscard]] std::string column_text(sqlite3_stmt* s, int col);
/// Binds text that outlives the step (SQLITE_STATIC: no copy).
inline int bind_text_static(sqlite3_stmt* s, int idx, std::string_view text) noexcept {
  return sqlite3_bind_text(s, idx, text.data(), static_cast<int>(text.size()), SQLITE_STATIC);
}

}  // namespace store::sql
