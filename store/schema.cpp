#include "store/schema.hpp"

#include <string>

namespace store::schema {

namespace {

// Version 1: the first released layout. Samples and events are already in
// their final form; sessions lack the learner configuration and there is no
// models table.
constexpr const char* kVersion1 = R"sql(
CREATE TABLE sessions (
  id          INTEGER PRIMARY KEY,
  start_utc   TEXT    NOT NULL,
  end_utc     TEXT,
  start_t_ns  INTEGER NOT NULL,
  end_t_ns    INTEGER,
  operator    TEXT    NOT NULL DEFAULT '',
  note        TEXT    NOT NULL DEFAULT '',
  modes_seen  TEXT    NOT NULL DEFAULT '[]',
  robot_json  TEXT    NOT NULL DEFAULT '{}',
  world_json  TEXT    NOT NULL DEFAULT '{}'
);
CREATE TABLE samples (
  session_id             INTEGER NOT NULL REFERENCES sessions(id),
  tick                   INTEGER NOT NULL,
  t_ns                   INTEGER NOT NULL,
  mode                   TEXT    NOT NULL,
  learning               INTEGER NOT NULL,
  sonar_m                TEXT    NOT NULL,
  compass_deg            REAL,
  caster_deg             REAL,
  enc_left_ticks         INTEGER NOT NULL,
  enc_right_ticks        INTEGER NOT NULL,
  wheel_meas_left_rad_s  REAL,
  wheel_meas_right_rad_s REAL,
  bumper_bits            INTEGER NOT NULL,
  estop                  INTEGER NOT NULL,
  motor_board_ok         INTEGER NOT NULL,
  sensor_board_ok        INTEGER NOT NULL,
  bad_frames             INTEGER NOT NULL,
  timeouts               INTEGER NOT NULL,
  extra                  TEXT    NOT NULL,
  truth_x_m              REAL,
  truth_y_m              REAL,
  truth_heading_rad      REAL,
  op_left_rad_s          REAL,
  op_right_rad_s         REAL,
  cmd_left_rad_s         REAL,
  cmd_right_rad_s        REAL,
  learner_left_rad_s     REAL,
  learner_right_rad_s    REAL,
  units                  INTEGER NOT NULL,
  PRIMARY KEY (session_id, tick)
) WITHOUT ROWID;
CREATE TABLE events (
  id          INTEGER PRIMARY KEY,
  session_id  INTEGER REFERENCES sessions(id),
  t_ns        INTEGER NOT NULL,
  tick        INTEGER,
  kind        TEXT    NOT NULL,
  detail      TEXT    NOT NULL DEFAULT '{}'
);
CREATE INDEX events_by_session ON events(session_id, t_ns);
PRAGMA user_version = 1;
)sql";

// Version 1 -> 2: snapshots of networks, and what a session needs to be
// retrained exactly (the learner configuration in force and the model the
// learner started from).
constexpr const char* kMigrate1To2 = R"sql(
CREATE TABLE models (
  id           INTEGER PRIMARY KEY,
  created_utc  TEXT    NOT NULL,
  name         TEXT    NOT NULL DEFAULT '',
  session_id   INTEGER REFERENCES sessions(id),
  trained_on   TEXT    NOT NULL DEFAULT '[]',
  units        INTEGER NOT NULL DEFAULT 0,
  model_json   TEXT    NOT NULL
);
ALTER TABLE sessions ADD COLUMN learner_json TEXT NOT NULL DEFAULT '{}';
ALTER TABLE sessions ADD COLUMN initial_model_id INTEGER REFERENCES models(id);
PRAGMA user_version = 2;
)sql";

// Version 2 -> 3: the daemon's odometry (issue 13), NULL for older rows
// and for samples without an estimate.
constexpr const char* kMigrate2To3 = R"sql(
ALTER TABLE samples ADD COLUMN pose_x_m REAL;
ALTER TABLE samples ADD COLUMN pose_y_m REAL;
ALTER TABLE samples ADD COLUMN pose_heading_rad REAL;
PRAGMA user_version = 3;
)sql";

// Version 3 -> 4: episodes (issue 29). A session is cut into stretches of a
// kind (demonstration, trial, correction, reset) with an outcome; each
// sample names the episode it belongs to, so that the samples of a
// discarded demonstration can be skipped by retraining without rewriting
// them (the writer may commit them after the episode ended).
constexpr const char* kMigrate3To4 = R"sql(
CREATE TABLE episodes (
  id                 INTEGER PRIMARY KEY,
  session_id         INTEGER REFERENCES sessions(id),
  kind               TEXT    NOT NULL,
  parent_id          INTEGER REFERENCES episodes(id),
  operator           TEXT    NOT NULL DEFAULT '',
  start_utc          TEXT    NOT NULL,
  end_utc            TEXT,
  start_tick         INTEGER NOT NULL,
  end_tick           INTEGER,
  start_t_ns         INTEGER NOT NULL,
  end_t_ns           INTEGER,
  start_x_m          REAL,
  start_y_m          REAL,
  start_heading_rad  REAL,
  units_start        INTEGER NOT NULL DEFAULT 0,
  units_end          INTEGER,
  outcome            TEXT,
  reason             TEXT    NOT NULL DEFAULT '',
  note               TEXT    NOT NULL DEFAULT '',
  discarded          INTEGER NOT NULL DEFAULT 0
);
CREATE INDEX episodes_by_session ON episodes(session_id, start_tick);
ALTER TABLE samples ADD COLUMN episode_id INTEGER REFERENCES episodes(id);
PRAGMA user_version = 4;
)sql";

// Version 4 -> 5: what the network was taught each tick (issue 28): the
// operator's command after the speed clip and slew limit with [learning]
// target = "limited", so that retraining learns what the online learner
// learned. NULL for older rows (their learner learned op_*) and for ticks
// that taught nothing.
constexpr const char* kMigrate4To5 = R"sql(
ALTER TABLE samples ADD COLUMN taught_left_rad_s REAL;
ALTER TABLE samples ADD COLUMN taught_right_rad_s REAL;
PRAGMA user_version = 5;
)sql";

// Version 5 -> 6 (issue 30): the energy system in every sample (NULL for
// older rows: "not recorded", as distinct from battery_present = 0, "no
// battery sensor"), and the camera's frames recorded at [camera]
// record_rate_hz, each with its control-clock capture time and the tick the
// blackboard had published then, so a replay and an export can put them
// beside the samples.
constexpr const char* kMigrate5To6 = R"sql(
ALTER TABLE samples ADD COLUMN battery_present INTEGER;
ALTER TABLE samples ADD COLUMN battery_voltage_v REAL;
ALTER TABLE samples ADD COLUMN battery_current_a REAL;
ALTER TABLE samples ADD COLUMN battery_charge_fraction REAL;
ALTER TABLE samples ADD COLUMN battery_temperature_c REAL;
CREATE TABLE camera_frames (
  session_id    INTEGER NOT NULL REFERENCES sessions(id),
  seq           INTEGER NOT NULL,
  tick          INTEGER,
  capture_t_ns  INTEGER NOT NULL,
  width         INTEGER NOT NULL,
  height        INTEGER NOT NULL,
  format        TEXT    NOT NULL,
  fx_px         REAL,
  fy_px         REAL,
  cx_px         REAL,
  cy_px         REAL,
  data          BLOB    NOT NULL,
  PRIMARY KEY (session_id, seq)
);
CREATE INDEX camera_frames_by_time ON camera_frames(session_id, capture_t_ns);
PRAGMA user_version = 6;
)sql";

// Index i holds the step from version i+1 to i+2.
constexpr const char* kMigrations[] = {kMigrate1To2, kMigrate2To3, kMigrate3To4, kMigrate4To5, kMigrate5To6};
static_assert(sizeof(kMigrations) / sizeof(kMigrations[0]) == kCurrentVersion - 1);

common::Error too_new(const sql::Connection& db, std::int64_t v) {
  return common::fail("db_version", db.path() + ": schema version " + std::to_string(v) +
                                        " is newer than this build reads (" + std::to_string(kCurrentVersion) +
                                        "); use a newer obms-store");
}

}  // namespace

const char* const kInsertSampleSql =
    "INSERT INTO samples (session_id, tick, t_ns, mode, learning, sonar_m, compass_deg, caster_deg,"
    " enc_left_ticks, enc_right_ticks, wheel_meas_left_rad_s, wheel_meas_right_rad_s, bumper_bits, estop,"
    " motor_board_ok, sensor_board_ok, bad_frames, timeouts, extra, truth_x_m, truth_y_m, truth_heading_rad,"
    " op_left_rad_s, op_right_rad_s, cmd_left_rad_s, cmd_right_rad_s, learner_left_rad_s, learner_right_rad_s,"
    " units, pose_x_m, pose_y_m, pose_heading_rad, episode_id, taught_left_rad_s, taught_right_rad_s,"
    " battery_present, battery_voltage_v, battery_current_a, battery_charge_fraction, battery_temperature_c)"
    " VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)";

const char* const kInsertFrameSql =
    "INSERT INTO camera_frames (session_id, seq, tick, capture_t_ns, width, height, format, fx_px, fy_px, cx_px,"
    " cy_px, data) VALUES (?,?,?,?,?,?,?,?,?,?,?,?)";

common::Result<void> configure_writer(sql::Connection& db) {
  // WAL: readers never block the writer and a crash leaves the last commit
  // intact; NORMAL: no fsync per commit (only at checkpoints), which keeps
  // the database consistent on a process crash and costs at most the last
  // transactions on a power loss.
  auto mode = db.query_text("PRAGMA journal_mode = WAL");
  if (!mode) return std::move(mode).error();
  if (*mode != "wal") {
    return common::fail("db_error", db.path() + ": cannot switch to WAL journal mode (got \"" + *mode +
                                        "\"); the store needs a file on a local file system");
  }
  // 16 MiB of page cache (negative = KiB): re-reading b-tree pages from the
  // file was a visible share of the insert cost with the 2 MiB default.
  return db.exec("PRAGMA synchronous = NORMAL; PRAGMA cache_size = -16384", "cannot set synchronous/cache_size");
}

common::Result<void> create_version_1(sql::Connection& db) {
  if (auto r = db.exec("BEGIN IMMEDIATE", "cannot start the schema transaction"); !r) return r;
  if (auto r = db.exec(kVersion1, "cannot create the version-1 schema"); !r) {
    (void)db.exec("ROLLBACK", "rollback");
    return r;
  }
  return db.exec("COMMIT", "cannot commit the version-1 schema");
}

common::Result<int> create_or_migrate(sql::Connection& db) {
  // IMMEDIATE takes the write lock first, so two processes opening a new file
  // at once cannot both create the schema.
  if (auto r = db.exec("BEGIN IMMEDIATE", "cannot lock the database to check its schema"); !r) {
    return std::move(r).error();
  }
  auto rollback_with = [&db](common::Error e) -> common::Result<int> {
    (void)db.exec("ROLLBACK", "rollback");
    return e;
  };
  auto version = db.query_int("PRAGMA user_version");
  if (!version) return rollback_with(std::move(version).error());
  const std::int64_t from = *version;
  if (from > kCurrentVersion) return rollback_with(too_new(db, from));
  if (from == 0) {
    auto tables = db.query_int("SELECT count(*) FROM sqlite_master WHERE type = 'table'");
    if (!tables) return rollback_with(std::move(tables).error());
    if (*tables != 0) {
      return rollback_with(common::fail("db_version", db.path() +
                                                          ": has tables but no obms schema version (user_version 0); "
                                                          "it is not an obms sensory-motor database"));
    }
    if (auto r = db.exec(kVersion1, "cannot create the schema"); !r) return rollback_with(std::move(r).error());
  }
  for (std::int64_t v = from == 0 ? 1 : from; v < kCurrentVersion; ++v) {
    const std::string what = "cannot migrate the schema from version " + std::to_string(v) + " to " +
                             std::to_string(v + 1);
    if (auto r = db.exec(kMigrations[v - 1], what); !r) return rollback_with(std::move(r).error());
  }
  if (auto r = db.exec("COMMIT", "cannot commit the schema"); !r) return std::move(r).error();
  return static_cast<int>(from);
}

common::Result<int> check_readable(sql::Connection& db) {
  auto version = db.query_int("PRAGMA user_version");
  if (!version) return std::move(version).error();
  if (*version > kCurrentVersion) return too_new(db, *version);
  if (*version < 1) {
    return common::fail("db_version", db.path() + ": no obms schema (user_version 0); not a sensory-motor database");
  }
  return static_cast<int>(*version);
}

}  // namespace store::schema
