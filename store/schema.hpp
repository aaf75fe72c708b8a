#pragma once
// The versioned schema of the sensory-motor database (SCHEMA.md documents
// every table and column). The version lives in PRAGMA user_version; a file
// of an older version is migrated step by step, inside one transaction, when
// a Store opens it for writing. A file of a newer version is refused.

#include "common/result.hpp"
#include "store/sqlite.hpp"

namespace store::schema {

/// The version this build writes.
inline constexpr int kCurrentVersion = 6;

/// Sets up a writing connection: WAL journal, synchronous=NORMAL and a
/// page cache large enough to keep the growing samples b-tree in memory.
/// Used by the Store and by the raw baseline of tools/bench_store.
common::Result<void> configure_writer(sql::Connection& db);

/// Creates the current schema in an empty database, or migrates an older one
/// to kCurrentVersion. Returns the version the file had before (0 = empty).
common::Result<int> create_or_migrate(sql::Connection& db);

/// Checks that a database opened read-only has a version this build reads
/// (1..kCurrentVersion); returns that version.
common::Result<int> check_readable(sql::Connection& db);

/// Creates the historical version-1 schema (no models table, no learner
/// columns on sessions). Kept so the v1 -> v2 migration is tested on a real
/// v1 file; never used by the daemon.
common::Result<void> create_version_1(sql::Connection& db);

/// The SQL that inserts one sample (shared by the Store writer and the raw
/// baseline of tools/bench_store, so both write exactly the same rows).
extern const char* const kInsertSampleSql;
/// The SQL that inserts one camera frame (schema 6, table camera_frames).
extern const char* const kInsertFrameSql;

}  // namespace store::schema
