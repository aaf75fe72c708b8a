// The writer: every field of a sample comes back bit for bit, sessions,
// events and models are recorded, and refusals (no session, full queue) are
// counted and reported, never silent.

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "store/reader.hpp"
#include "store/robot_json.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using store_test::make_sample;
using obms_test::TempDir;

TEST(Store, RoundTripsEveryFieldOfEverySample) {
  TempDir dir;
  const std::string path = dir.file("rt.db");
  constexpr std::uint64_t kCount = 3000;
  store::SessionId id = 0;
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok()) << s.error().message;
    auto sid = (*s)->start_session({"ana", "round trip", "{}", "{}", "{}", std::nullopt, 0ns});
    ASSERT_TRUE(sid.ok());
    id = *sid;
    for (std::uint64_t tick = 0; tick < kCount; ++tick) {
      store::Sample sample = make_sample(tick);
      if (tick == 7) sample.frame.compass_heading_deg = std::numeric_limits<double>::quiet_NaN();
      if (tick == 8) sample.frame.sonar_range_m[2] = std::numeric_limits<double>::infinity();
      while (!(*s)->offer(sample)) std::this_thread::yield();  // test only: wait for room
    }
    ASSERT_TRUE((*s)->flush().ok());
    const auto st = (*s)->stats();
    EXPECT_EQ(st.committed, kCount);
    EXPECT_EQ(st.offered, kCount);
    EXPECT_EQ(st.last_committed_tick, kCount - 1);
    EXPECT_TRUE(st.writing_ok);
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto cursor = r->samples(id);
  ASSERT_TRUE(cursor.ok());
  store::Sample got;
  for (std::uint64_t tick = 0; tick < kCount; ++tick) {
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok()) << more.error().message;
    ASSERT_TRUE(*more) << "missing tick " << tick;
    store::Sample want = make_sample(tick);
    if (tick == 7) want.frame.compass_heading_deg = std::numeric_limits<double>::quiet_NaN();
    if (tick == 8) want.frame.sonar_range_m[2] = std::numeric_limits<double>::infinity();
    ASSERT_EQ(store_test::sample_difference(got, want), "") << "tick " << tick;
  }
  auto end = cursor->next(got);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(*end);
}

TEST(Store, RecordsSessionsWithTheirConfigurationAndModes) {
  TempDir dir;
  const std::string path = dir.file("sessions.db");
  const std::string robot = store::robot_to_json(hal::RobotDescription{});
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    auto first = (*s)->start_session({"ana", "lap 1", robot, R"({"world":"corridor"})", R"({"eta":0.3})",
                                      std::nullopt, 5s});
    ASSERT_TRUE(first.ok());
    EXPECT_EQ((*s)->current_session(), *first);
    for (std::uint64_t tick = 0; tick < 250; ++tick) ASSERT_TRUE((*s)->offer(make_sample(tick)));
    // Starting the next session ends the first one.
    auto second = (*s)->start_session({"bo", "lap 2", "{}", "{}", "{}", std::nullopt, 9s});
    ASSERT_TRUE(second.ok());
    EXPECT_EQ(*second, *first + 1);
    ASSERT_TRUE((*s)->offer(make_sample(0)));
    ASSERT_TRUE((*s)->end_session(11s).ok());
    EXPECT_FALSE((*s)->current_session().has_value());
    auto again = (*s)->end_session(12s);
    ASSERT_FALSE(again.ok());
    EXPECT_EQ(again.error().code, "no_session");
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto all = r->sessions();
  ASSERT_TRUE(all.ok());
  ASSERT_EQ(all->size(), 2u);
  const store::SessionInfo& a = (*all)[0];
  EXPECT_EQ(a.operator_name, "ana");
  EXPECT_EQ(a.note, "lap 1");
  EXPECT_EQ(a.robot_json, robot);
  EXPECT_EQ(a.world_json, R"({"world":"corridor"})");
  EXPECT_EQ(a.learner_json, R"({"eta":0.3})");
  EXPECT_EQ(a.start_t, 5s);
  EXPECT_EQ(a.end_t, 9s);
  EXPECT_TRUE(a.end_utc.has_value());
  EXPECT_EQ(a.sample_count, 250u);
  EXPECT_EQ(a.learning_samples, 125u);
  EXPECT_EQ(a.first_tick, 0u);
  EXPECT_EQ(a.last_tick, 249u);
  EXPECT_EQ(a.modes_seen, (std::vector<std::string>{"teleop", "autonomous"}));
  EXPECT_EQ((*all)[1].end_t, 11s);
  EXPECT_EQ((*all)[1].modes_seen, std::vector<std::string>{"teleop"});
  auto desc = store::robot_from_json(a.robot_json);
  ASSERT_TRUE(desc.ok());
  EXPECT_EQ(desc->sonars.size(), 7u);
  EXPECT_EQ(desc->sonars[0].angle_deg, -90.0);
}

TEST(Store, DestructorEndsTheOpenSessionAtTheLastSample) {
  TempDir dir;
  const std::string path = dir.file("end.db");
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*s)->start_session({}).ok());
    for (std::uint64_t tick = 0; tick < 10; ++tick) ASSERT_TRUE((*s)->offer(make_sample(tick)));
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto info = r->session(1);
  ASSERT_TRUE(info.ok());
  EXPECT_EQ(info->sample_count, 10u);
  EXPECT_EQ(info->end_t, make_sample(9).frame.t);
}

TEST(Store, RecordsEventsAndModels) {
  TempDir dir;
  const std::string path = dir.file("events.db");
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    EXPECT_TRUE((*s)->log_event({"connection", 1s, std::nullopt, R"({"peer":"127.0.0.1:4000"})"}));
    auto id = (*s)->start_session({});
    ASSERT_TRUE(id.ok());
    EXPECT_TRUE((*s)->log_event({"mode", 2s, 10, R"({"from":"idle","to":"teleop"})"}));
    EXPECT_TRUE((*s)->log_event({"estop", 3s, 20, R"({"cause":"bumper"})"}));
    auto m1 = (*s)->save_model({"online", R"({"format":"x"})", 12, {*id}, *id});
    auto m2 = (*s)->save_model({"second", "{}", 0, {}, std::nullopt});
    ASSERT_TRUE(m1.ok() && m2.ok());
    EXPECT_EQ(*m2, *m1 + 1);
    ASSERT_TRUE((*s)->flush().ok());
  }
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto ev = r->events(1);
  ASSERT_TRUE(ev.ok());
  ASSERT_EQ(ev->size(), 2u);  // the connection came before the session
  EXPECT_EQ((*ev)[0].kind, "mode");
  EXPECT_EQ((*ev)[0].tick, 10u);
  EXPECT_EQ((*ev)[0].t, 2s);
  EXPECT_EQ(nlohmann::json::parse((*ev)[0].detail_json)["to"], "teleop");
  EXPECT_EQ((*ev)[1].kind, "estop");
  auto m = r->model(1);
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->name, "online");
  EXPECT_EQ(m->units, 12u);
  EXPECT_EQ(m->session_id, 1);
  EXPECT_EQ(m->trained_on, std::vector<store::SessionId>{1});
  EXPECT_EQ(m->model_json, R"({"format":"x"})");
  auto missing = r->model(99);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, "no_model");
}

TEST(Store, OfferWithoutASessionIsRefusedAndCounted) {
  TempDir dir;
  auto s = store::Store::open(dir.file("idle.db"));
  ASSERT_TRUE(s.ok());
  EXPECT_FALSE((*s)->offer(make_sample(0)));
  EXPECT_FALSE((*s)->offer(make_sample(1)));
  EXPECT_EQ((*s)->stats().dropped_no_session, 2u);
  EXPECT_EQ((*s)->stats().offered, 0u);
}

TEST(Store, OverflowIsCountedAndRecordedAsAnEvent) {
  TempDir dir;
  const std::string path = dir.file("overflow.db");
  store::StoreOptions opt;
  opt.queue_capacity = 4;
  opt.busy_timeout_ms = 5000;
  auto s = store::Store::open(path, opt);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->start_session({}).ok());
  ASSERT_TRUE((*s)->flush().ok());
  // Another process-like connection holds the write lock: the writer stalls
  // on its first insert, so the 4-slot ring fills and offer() must refuse.
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->exec("BEGIN IMMEDIATE", "lock").ok());
  std::uint64_t accepted = 0;
  for (std::uint64_t tick = 0; tick < 200; ++tick) accepted += (*s)->offer(make_sample(tick)) ? 1 : 0;
  ASSERT_TRUE(other->exec("COMMIT", "unlock").ok());
  ASSERT_TRUE((*s)->flush().ok());
  const auto st = (*s)->stats();
  EXPECT_EQ(st.offered, accepted);
  EXPECT_EQ(st.dropped_full, 200 - accepted);
  EXPECT_GE(st.dropped_full, 190u);
  EXPECT_EQ(st.committed, accepted);
  // The writer reports the overflow into the session's events once it can.
  ASSERT_TRUE((*s)->log_event({"note", 1s, std::nullopt, "{}"}));
  ASSERT_TRUE((*s)->flush().ok());
  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto ev = r->events(1);
  ASSERT_TRUE(ev.ok());
  bool reported = false;
  for (const auto& e : *ev) {
    if (e.kind == "store_overflow") {
      reported = nlohmann::json::parse(e.detail_json)["dropped_total"].get<std::uint64_t>() == st.dropped_full;
    }
  }
  EXPECT_TRUE(reported);
}

}  // namespace

namespace {

TEST(RobotJson, RefusesValuesADescriptionCannotHold) {
  // Found by tools/fuzz_store: 1e300 ticks per revolution was cast to
  // uint32_t (undefined behaviour), and 20 extra sensors were accepted
  // although a SensorFrame carries at most 16.
  auto r = store::robot_from_json(R"({"encoder_ticks_per_rev": 1e300})");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_robot_json");
  EXPECT_EQ(r.error().message,
            "robot_json: key \"encoder_ticks_per_rev\": expected an integer in [0, 4294967295], got 1e+300");
  r = store::robot_from_json(R"({"encoder_ticks_per_rev": -1})");
  ASSERT_FALSE(r.ok());
  std::string many = R"({"extra_sensors": [)";
  for (int i = 0; i < 17; ++i) many += std::string(i ? "," : "") + R"({"name": "e", "unit": "m"})";
  r = store::robot_from_json(many + "]}");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "robot_json: 17 extra sensors, at most 16");
  auto ok = store::robot_from_json(R"({"encoder_ticks_per_rev": 4096})");
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->encoder_ticks_per_rev, 4096u);
}

}  // namespace
