#include "store/sqlite.hpp"

namespace store::sql {

namespace {

const char* hint_for(int primary_rc) noexcept {
  switch (primary_rc) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return "another connection or process holds the lock; close it or retry later";
    case SQLITE_READONLY:
      return "the file or its directory is not writable; check permissions and the mount";
    case SQLITE_FULL:
      return "the disk is full or the database reached its size limit (max_page_count)";
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return "the file is damaged or not an SQLite database; run `obms-store check` or move it aside";
    case SQLITE_CANTOPEN:
      return "check that the directory exists and that the file may be opened";
    case SQLITE_IOERR:
      return "the operating system reported an I/O error";
    case SQLITE_PERM:
    case SQLITE_AUTH:
      return "access was denied";
    default:
      return "unexpected SQLite failure";
  }
}

}  // namespace

const char* error_code_for(int sqlite_rc) noexcept {
  switch (sqlite_rc & 0xff) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return "db_locked";
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return "db_readonly";
    case SQLITE_FULL:
      return "db_full";
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return "db_corrupt";
    case SQLITE_CANTOPEN:
      return "db_cantopen";
    case SQLITE_IOERR:
      return "db_io";
    default:
      return "db_error";
  }
}

bool is_database_error(const common::Error& e) noexcept {
  for (const char* code : {"db_locked", "db_readonly", "db_full", "db_corrupt", "db_cantopen", "db_io", "db_error",
                           "db_version"}) {
    if (e.code == code) return true;
  }
  return false;
}

common::Error make_error(sqlite3* db, const std::string& path, int rc, std::string_view what) {
  std::string msg = path;
  msg += ": ";
  msg += what;
  msg += ": ";
  // The connection's message is more specific than the generic one when it
  // belongs to this failure; after an open failure it may be all we have.
  const char* detail = db != nullptr && sqlite3_extended_errcode(db) == rc ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  msg += detail;
  msg += " (";
  msg += hint_for(rc & 0xff);
  msg += ")";
  return common::fail(error_code_for(rc), std::move(msg));
}

common::Result<Connection> Connection::open(const std::string& path, OpenMode mode, int busy_timeout_ms) {
  int flags = SQLITE_OPEN_NOMUTEX;  // one thread per connection
  switch (mode) {
    case OpenMode::read_write_create: flags |= SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE; break;
    case OpenMode::read_write: flags |= SQLITE_OPEN_READWRITE; break;
    case OpenMode::read_only: flags |= SQLITE_OPEN_READONLY; break;
  }
  sqlite3* raw = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &raw, flags, nullptr);
  DbHandle db(raw);
  if (rc != SQLITE_OK) return make_error(db.get(), path, rc, "cannot open database");
  sqlite3_extended_result_codes(db.get(), 1);
  sqlite3_busy_timeout(db.get(), busy_timeout_ms);
  Connection c(std::move(db), path);
  // Opening is lazy: read the schema now so a file of garbage is reported
  // here, by name, and not at the first write in the middle of a session.
  if (auto r = c.query_int("SELECT count(*) FROM sqlite_master"); !r) return std::move(r).error();
  if (mode != OpenMode::read_only && sqlite3_db_readonly(c.get(), "main") == 1) {
    return make_error(c.get(), path, SQLITE_READONLY, "database opened for writing is read-only");
  }
  return c;
}

common::Result<void> Connection::exec(std::string_view sql, std::string_view what) {
  char* errmsg = nullptr;
  const std::string text(sql);
  const int rc = sqlite3_exec(db_.get(), text.c_str(), nullptr, nullptr, &errmsg);
  sqlite3_free(errmsg);
  if (rc != SQLITE_OK) return error(rc, what);
  return {};
}

common::Result<StmtHandle> Connection::prepare(std::string_view sql) {
  sqlite3_stmt* raw = nullptr;
  const int rc = sqlite3_prepare_v3(db_.get(), sql.data(), static_cast<int>(sql.size()), SQLITE_PREPARE_PERSISTENT,
                                    &raw, nullptr);
  StmtHandle s(raw);
  if (rc != SQLITE_OK) return error(rc, "cannot prepare \"" + std::string(sql.substr(0, 60)) + "\"");
  return s;
}

common::Result<std::int64_t> Connection::query_int(std::string_view sql) {
  auto s = prepare(sql);
  if (!s) return std::move(s).error();
  const int rc = sqlite3_step(s->get());
  if (rc == SQLITE_ROW) return static_cast<std::int64_t>(sqlite3_column_int64(s->get(), 0));
  if (rc == SQLITE_DONE) return std::int64_t{0};
  return error(rc, "query \"" + std::string(sql.substr(0, 60)) + "\" failed");
}

common::Result<std::string> Connection::query_text(std::string_view sql) {
  auto s = prepare(sql);
  if (!s) return std::move(s).error();
  const int rc = sqlite3_step(s->get());
  if (rc == SQLITE_ROW) return column_text(s->get(), 0);
  if (rc == SQLITE_DONE) return std::string{};
  return error(rc, "query \"" + std::string(sql.substr(0, 60)) + "\" failed");
}

common::Error Connection::error(int rc, std::string_view what) const { return make_error(db_.get(), path_, rc, what); }

std::string column_text(sqlite3_stmt* s, int col) {
  const auto* p = sqlite3_column_text(s, col);
  if (p == nullptr) return {};
  return std::string(reinterpret_cast<const char*>(p), static_cast<std::size_t>(sqlite3_column_bytes(s, col)));
}

}  // namespace store::sql
