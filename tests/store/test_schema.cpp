// Schema creation, the v1 -> v2 migration on a real v1 file, and refusal of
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
    auto ins = db->prepare(store::schema::kInsertSampleSql);
    ASSERT_TRUE(ins.ok());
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
  EXPECT_EQ(query(path, "PRAGMA user_version"), 2);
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
    EXPECT_EQ(store_test::sample_difference(got, store_test::make_sample(tick)), "") << "tick " << tick;
  }
  auto models = r->models();
  ASSERT_TRUE(models.ok());
  ASSERT_EQ(models->size(), 1u);
  EXPECT_EQ(models->front().name, "after migration");
  EXPECT_EQ(models->front().trained_on, std::vector<store::SessionId>{1});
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
