// Schema creation, the migrations (v1 -> ... -> v6) on real v1, v4 and v5 files, and refusal of
// files this build cannot interpret.

#include <gtest/gtest.h>

#include "store/codec.hpp"
#include "store/reader.hpp"
#include "store/schema.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using obms_test::TempDir;

std::int64_t query(const std::string& path, const std::string& sql) {
  auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_only, 100);
  EXPECT_TRUE(db.ok()) << db.error().message;
  auto v = db->query_int(sql);
  EXPECT_TRUE(v.ok()) << v.error().message;
  return v.ok() ? *v : -1;
}

// The sample insert of schema versions 1 and 2 (before the odometry columns).
constexpr const char* kInsertVersion1Sample =
    "INSERT INTO samples (session_id, tick, t_ns, mode, learning, sonar_m, compass_deg, caster_deg,"
    " enc_left_ticks, enc_right_ticks, wheel_meas_left_rad_s, wheel_meas_right_rad_s, bumper_bits, estop,"
    " motor_board_ok, sensor_board_ok, bad_frames, timeouts, extra, truth_x_m, truth_y_m, truth_heading_rad,"
    " op_left_rad_s, op_right_rad_s, cmd_left_rad_s, cmd_right_rad_s, learner_left_rad_s, learner_right_rad_s,"
    " units) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?,?)";

TEST(Schema, NewFileGetsCurrentVersionInWalMode) {
  TempDir dir;
  const std::string path = dir.file("new.db");
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), store::schema::kCurrentVersion);
  EXPECT_EQ(query(path, "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name IN "
                        "('sessions', 'samples', 'events', 'models')"),
            4);
  auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_only, 100);
  ASSERT_TRUE(db.ok());
  EXPECT_EQ(*db->query_text("PRAGMA journal_mode"), "wal");
}

TEST(Schema, MigratesAVersion1FileKeepingItsData) {
  TempDir dir;
  const std::string path = dir.file("v1.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(store::schema::create_version_1(*db).ok());
    ASSERT_TRUE(db->exec("INSERT INTO sessions (id, start_utc, start_t_ns, operator, note) "
                         "VALUES (1, '2026-01-01T00:00:00.000Z', 0, 'ana', 'v1 run')",
                         "seed")
                    .ok());
    // The insert a version-1 writer used: no odometry columns (schema 3).
    auto ins = db->prepare(kInsertVersion1Sample);
    ASSERT_TRUE(ins.ok()) << ins.error().message;
    for (std::uint64_t tick = 0; tick < 20; ++tick) {
      store::codec::RowText text;
      const store::Sample sample = store_test::make_sample(tick);  // bound without copy: must outlive the step
      ASSERT_EQ(store::codec::bind_sample(ins->get(), 1, sample, text), SQLITE_OK);
      ASSERT_EQ(sqlite3_step(ins->get()), SQLITE_DONE);
      sqlite3_reset(ins->get());
    }
  }
  ASSERT_EQ(query(path, "PRAGMA user_version"), 1);
  {
    // A v1 file is readable as it is (no models, empty learner column).
    auto r = store::Reader::open(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->schema_version(), 1);
    auto m = r->models();
    ASSERT_TRUE(m.ok());
    EXPECT_TRUE(m->empty());
    auto info = r->session(1);
    ASSERT_TRUE(info.ok()) << info.error().message;
    EXPECT_EQ(info->learner_json, "{}");
  }
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto model = (*s)->save_model({"after migration", R"({"net":1})", 3, {1}, std::nullopt});
    ASSERT_TRUE(model.ok());
    auto id = (*s)->start_session({});
    ASSERT_TRUE(id.ok());
    EXPECT_EQ(*id, 2);  // ids continue after the migrated rows
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), store::schema::kCurrentVersion);
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto old = r->session(1);
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->operator_name, "ana");
  EXPECT_EQ(old->note, "v1 run");
  EXPECT_EQ(old->sample_count, 20u);
  EXPECT_FALSE(old->initial_model_id.has_value());
  auto cursor = r->samples(1);
  ASSERT_TRUE(cursor.ok());
  store::Sample got;
  for (std::uint64_t tick = 0; tick < 20; ++tick) {
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok() && *more);
    store::Sample want = store_test::make_sample(tick);
    want.pose.reset();  // a version-1 row has no odometry
    want.frame.battery = {};  // nor a battery (schema 6)
    EXPECT_EQ(store_test::sample_difference(got, want), "") << "tick " << tick;
  }
  auto models = r->models();
  ASSERT_TRUE(models.ok());
  ASSERT_EQ(models->size(), 1u);
  EXPECT_EQ(models->front().name, "after migration");
  EXPECT_EQ(models->front().trained_on, std::vector<store::SessionId>{1});
}

// Schema 3 (issue 13): the odometry of new samples is stored and read back
// after a migration; the old rows read as "no pose".
TEST(Schema, MigratedFileStoresTheOdometryOfNewSamples) {
  TempDir dir;
  const std::string path = dir.file("v1pose.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(store::schema::create_version_1(*db).ok());
  }
  store::Sample with_pose = store_test::make_sample(4);
  ASSERT_TRUE(with_pose.pose.has_value());
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto id = (*s)->start_session({});
    ASSERT_TRUE(id.ok());
    ASSERT_TRUE((*s)->offer(with_pose));
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), store::schema::kCurrentVersion);
  EXPECT_EQ(query(path, "SELECT COUNT(*) FROM samples WHERE pose_x_m IS NOT NULL"), 1);
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto cursor = r->samples(1);
  ASSERT_TRUE(cursor.ok());
  store::Sample got;
  auto more = cursor->next(got);
  ASSERT_TRUE(more.ok() && *more);
  EXPECT_EQ(store_test::sample_difference(got, with_pose), "");
}

// Schema 4 (issue 29): a migrated file gets the episodes table; old samples
// belong to no episode, new ones name theirs, and an episode's row reads back
// with its start, end and outcome.
TEST(Schema, MigratedFileRecordsEpisodes) {
  TempDir dir;
  const std::string path = dir.file("v1episodes.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(store::schema::create_version_1(*db).ok());
  }
  store::EpisodeId episode = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(store_test::make_sample(1)));
    auto e = (*s)->begin_episode({"trial", std::nullopt, "ana", "from the door", 2, std::chrono::milliseconds(20),
                                  hal::Pose2D{1.5, -0.5, 0.25}, 3});
    ASSERT_TRUE(e.ok()) << e.error().message;
    episode = *e;
    store::Sample in = store_test::make_sample(2);
    in.episode = episode;
    ASSERT_TRUE((*s)->offer(in));
    ASSERT_TRUE((*s)->end_episode(episode, {2, std::chrono::milliseconds(20), "failure", "takeover", "hit the chair", false, 4}).ok());
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), store::schema::kCurrentVersion);
  EXPECT_EQ(query(path, "SELECT COUNT(*) FROM samples WHERE episode_id IS NULL"), 1);
  EXPECT_EQ(query(path, "SELECT COUNT(*) FROM samples WHERE episode_id = " + std::to_string(episode)), 1);
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto rows = r->episodes(1);
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  ASSERT_EQ(rows->size(), 1u);
  const store::EpisodeRow& row = rows->front();
  EXPECT_EQ(row.kind, "trial");
  EXPECT_EQ(row.operator_name, "ana");
  EXPECT_EQ(row.start_tick, 2u);
  EXPECT_EQ(row.end_tick, std::optional<std::uint64_t>(2));
  ASSERT_TRUE(row.start_pose.has_value());
  EXPECT_DOUBLE_EQ(row.start_pose->x_m, 1.5);
  EXPECT_DOUBLE_EQ(row.start_pose->heading_rad, 0.25);
  EXPECT_EQ(row.outcome, "failure");
  EXPECT_EQ(row.reason, "takeover");
  EXPECT_EQ(row.note, "from the door; hit the chair");
  EXPECT_EQ(row.units_start, 3u);
  EXPECT_EQ(row.units_end, std::optional<std::uint32_t>(4));
  EXPECT_FALSE(row.discarded);
  auto cursor = r->samples(1);
  ASSERT_TRUE(cursor.ok());
  store::Sample got;
  ASSERT_TRUE(cursor->next(got).ok());
  EXPECT_EQ(got.episode, 0);
  ASSERT_TRUE(cursor->next(got).ok());
  EXPECT_EQ(got.episode, episode);
}

// What schema 6 added, dropped again: a current file becomes exactly the
// version-5 layout (the columns and table the 5 -> 6 step creates).
constexpr const char* kDropVersion6 =
    "DROP INDEX camera_frames_by_time; DROP TABLE camera_frames; "
    "ALTER TABLE samples DROP COLUMN battery_present; ALTER TABLE samples DROP COLUMN battery_voltage_v; "
    "ALTER TABLE samples DROP COLUMN battery_current_a; ALTER TABLE samples DROP COLUMN battery_charge_fraction; "
    "ALTER TABLE samples DROP COLUMN battery_temperature_c; ";

// Schema 6 (issue 30): the battery in every sample. A version-5 file (a
// current one with schema 6's additions dropped, and its version set back)
// reads its rows without a battery, read-only and after the migration a
// Store does on opening it; new samples store theirs, bit for bit, and the
// camera_frames table exists.
TEST(Schema, AVersion5FileReadsNoBatteryAndMigratesToStoreIt) {
  TempDir dir;
  const std::string path = dir.file("v5.db");
  const store::Sample old_sample = store_test::make_sample(3);  // tick 3: a battery with its temperature
  ASSERT_TRUE(old_sample.frame.battery.present && old_sample.frame.battery.temperature_c);
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(old_sample));
    ASSERT_TRUE((*s)->flush().ok());
  }
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
    ASSERT_TRUE(db.ok()) << db.error().message;
    ASSERT_TRUE(db->exec(std::string(kDropVersion6) + "PRAGMA user_version = 5", "make a version-5 file").ok());
  }
  EXPECT_EQ(query(path, "SELECT count(*) FROM sqlite_master WHERE name = 'camera_frames'"), 0);
  store::Sample want_old = old_sample;
  want_old.frame.battery = {};  // a version-5 row does not record the battery
  {
    auto r = store::Reader::open(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->schema_version(), 5);
    auto cursor = r->samples(1);
    ASSERT_TRUE(cursor.ok()) << cursor.error().message;
    store::Sample got;
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok() && *more);
    EXPECT_EQ(store_test::sample_difference(got, want_old), "");
  }
  const store::Sample new_sample = store_test::make_sample(6);
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(new_sample));
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), 6);
  EXPECT_EQ(query(path, "SELECT count(*) FROM camera_frames"), 0);
  EXPECT_EQ(query(path, "SELECT count(*) FROM samples WHERE session_id = 1 AND battery_present IS NULL"), 1);
  EXPECT_EQ(query(path, "SELECT count(*) FROM samples WHERE session_id = 2 AND battery_present = 1"), 1);
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  for (const auto& [session, want] : {std::pair<store::SessionId, store::Sample>{1, want_old}, {2, new_sample}}) {
    auto cursor = r->samples(session);
    ASSERT_TRUE(cursor.ok()) << cursor.error().message;
    store::Sample got;
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok() && *more) << "session " << session;
    EXPECT_EQ(store_test::sample_difference(got, want), "") << "session " << session;
  }
}

// Schema 5 (issue 28): what the network was taught each tick. A version-4
// file (made here from a current one by dropping the two columns, which is
// exactly the version-4 layout) reads NULL taught columns, read-only as well
// as after the migration a Store does on opening it; new samples store theirs.
TEST(Schema, AVersion4FileReadsNoTaughtCommandAndMigratesToStoreIt) {
  TempDir dir;
  const std::string path = dir.file("v4.db");
  store::Sample old_sample = store_test::make_sample(2);
  old_sample.taught_cmd = hal::WheelCommand{0.25, -0.5};
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(old_sample));
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "SELECT COUNT(*) FROM samples WHERE taught_left_rad_s = 0.25 AND taught_right_rad_s = -0.5"), 1);
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
    ASSERT_TRUE(db.ok()) << db.error().message;
    ASSERT_TRUE(db->exec("ALTER TABLE samples DROP COLUMN taught_left_rad_s; "
                         "ALTER TABLE samples DROP COLUMN taught_right_rad_s; " + std::string(kDropVersion6) +
                             "PRAGMA user_version = 4",
                         "make a version-4 file")
                    .ok());
  }
  store::Sample want_old = old_sample;
  want_old.taught_cmd.reset();  // a version-4 row does not say what was taught
  want_old.frame.battery = {};  // nor the battery (schema 6)
  {
    auto r = store::Reader::open(path);
    ASSERT_TRUE(r.ok()) << r.error().message;
    EXPECT_EQ(r->schema_version(), 4);
    auto cursor = r->samples(1);
    ASSERT_TRUE(cursor.ok()) << cursor.error().message;
    store::Sample got;
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok() && *more);
    EXPECT_EQ(store_test::sample_difference(got, want_old), "");
  }
  store::Sample new_sample = store_test::make_sample(4);
  new_sample.taught_cmd = hal::WheelCommand{1.125, 0.75};
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    ASSERT_TRUE((*s)->start_session({}).ok());
    ASSERT_TRUE((*s)->offer(new_sample));
    ASSERT_TRUE((*s)->flush().ok());
  }
  EXPECT_EQ(query(path, "PRAGMA user_version"), store::schema::kCurrentVersion);
  EXPECT_EQ(query(path, "SELECT COUNT(*) FROM samples WHERE taught_left_rad_s IS NULL AND taught_right_rad_s IS NULL"), 1);
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  for (const auto& [session, want] : {std::pair<store::SessionId, store::Sample>{1, want_old}, {2, new_sample}}) {
    auto cursor = r->samples(session);
    ASSERT_TRUE(cursor.ok()) << cursor.error().message;
    store::Sample got;
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok() && *more) << "session " << session;
    EXPECT_EQ(store_test::sample_difference(got, want), "") << "session " << session;
  }
}

TEST(Schema, RefusesAFileOfANewerVersion) {
  TempDir dir;
  const std::string path = dir.file("future.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(db->exec("CREATE TABLE sessions (id INTEGER); PRAGMA user_version = 99", "seed").ok());
  }
  auto s = store::Store::open(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, "db_version");
  EXPECT_NE(s.error().message.find(path), std::string::npos);
  EXPECT_NE(s.error().message.find("99"), std::string::npos);
  auto r = store::Reader::open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "db_version");
}

TEST(Schema, RefusesADatabaseThatIsNotAnObmsStore) {
  TempDir dir;
  const std::string path = dir.file("other.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(db->exec("CREATE TABLE recipes (name TEXT)", "seed").ok());
  }
  auto s = store::Store::open(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, "db_version");
  EXPECT_NE(s.error().message.find("not an obms"), std::string::npos);
  EXPECT_EQ(query(path, "SELECT count(*) FROM sqlite_master WHERE name = 'samples'"), 0);  // untouched
}

}  // namespace

namespace {

TEST(Codec, NullModeColumnReadsAsAnEmptyMode) {
  // Found by tools/fuzz_store: a NULL mode (a damaged file) reached
  // memcpy(dst, nullptr, 0), which is undefined behaviour (UBSan reports it).
  auto db = store::sql::Connection::open(":memory:", store::sql::OpenMode::read_write_create, 0);
  ASSERT_TRUE(db.ok()) << db.error().message;
  auto s = db->prepare(
      "SELECT 5, 0, NULL, 0, '[]', NULL, NULL, 0, 0, NULL, NULL, 0, 0, 1, 1, 0, 0, '[]',"
      " NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL, 0");
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_EQ(sqlite3_step(s->get()), SQLITE_ROW);
  store::Sample out;
  auto r = store::codec::read_sample(s->get(), 0, out);
  ASSERT_TRUE(r.ok()) << r.error().message;
  EXPECT_EQ(out.tick, 5u);
  EXPECT_EQ(store::codec::mode_view(out.mode), "");
  EXPECT_EQ(store::codec::mode_view(store::codec::make_mode({})), "");
}

}  // namespace
