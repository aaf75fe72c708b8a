// Issue 26: the live telemetry (telemetry_of a Snapshot, what TCP, Foxglove
// and MQTT clients get) and obms-store's MCAP export (tick_telemetry of a
// stored sample, read back from a real SQLite file) give the same telemetry
// for the same tick, field by field. The export used to have its own builder,
// which reported estop false for a tick in estop whose frame did not say so.
#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "obms/net/telemetry_encoder.hpp"
#include "obms/net/tick_telemetry.hpp"
#include "store/codec.hpp"
#include "store/reader.hpp"
#include "store/store.hpp"
#include "tests/obms/harness.hpp"
#include "tests/support/temp_dir.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using obms_test::TempDir;
using proto::Json;

// A tick as the control loop leaves it, with every field the store keeps
// set to something that is not a default. The live-only fields (fault,
// deadman, lease, ...) stay at their defaults: a stored sample has none.
Snapshot snapshot_of_tick(std::string_view mode, SafetyState safety) {
  Snapshot s;
  s.tick = 4242;
  s.t = common::Duration(212'100'000'123);
  s.mode.set(mode);
  s.safety = safety;
  s.learning = true;
  hal::SensorFrame& f = s.frame;
  f.t = s.t;  // the supervisor reads the frame at the tick's time
  f.sonar_count = 7;
  for (std::size_t i = 0; i < 7; ++i) f.sonar_range_m[i] = 0.3 + 0.1234567 * static_cast<double>(i);
  f.compass_heading_deg = -37.25;
  f.caster_angle_deg = 12.5;
  f.wheel_speed_rad_s = {1.0625, -0.75};
  f.truth = hal::Pose2D{1.5, -2.25, 0.3};
  s.pose = hal::Pose2D{1.4, -2.2, 0.29};
  s.wheel_cmd = {1.1, -0.8};
  s.operator_cmd = hal::WheelCommand{1.2, -0.9};
  s.learner_out = std::array<double, 2>{0.95, -0.7};
  s.units = 17;
  return s;
}

// The sample the supervisor records for that tick (Supervisor::record_sample).
store::Sample sample_of_tick(const Snapshot& s) {
  store::Sample out;
  out.tick = s.tick;
  out.mode = store::codec::make_mode(s.mode.view());
  out.learning = s.learning;
  out.frame = s.frame;
  out.pose = s.pose;
  out.operator_cmd = s.operator_cmd;
  out.wheel_cmd = s.wheel_cmd;
  out.learner_out_rad_s = s.learner_out;
  out.units = s.units;
  return out;
}

// The sample as obms-store's export reads it: through a real database file.
store::Sample stored(const store::Sample& sample) {
  TempDir dir("obms-tick-telemetry");
  const std::string path = dir.file("obms.db");
  store::SessionId id = 0;
  {
    auto st = store::Store::open(path);
    EXPECT_TRUE(st.ok()) << st.error().message;
    if (!st.ok()) return {};
    auto sid = (*st)->start_session({"test", "one tick", "{}", "{}", "{}", std::nullopt, 0ns});
    EXPECT_TRUE(sid.ok());
    id = *sid;
    while (!(*st)->offer(sample)) std::this_thread::yield();  // test only: wait for room
    EXPECT_TRUE((*st)->flush().ok());
  }
  auto reader = store::Reader::open(path);
  EXPECT_TRUE(reader.ok());
  auto cursor = reader->samples(id);
  EXPECT_TRUE(cursor.ok());
  store::Sample got;
  auto more = cursor->next(got);
  EXPECT_TRUE(more.ok() && *more);
  return got;
}

// Every key of either telemetry object, compared one by one so that a
// failure names the field.
void expect_same_fields(const Json& live, const Json& exported, const std::string& what) {
  std::set<std::string> keys;
  for (const auto& [k, v] : live.items()) keys.insert(k);
  for (const auto& [k, v] : exported.items()) keys.insert(k);
  for (const auto& k : keys) {
    EXPECT_EQ(live.value(k, Json()), exported.value(k, Json())) << what << ": field " << k;
  }
}

void expect_paths_agree(std::string_view mode, SafetyState safety, std::uint8_t bumpers, bool board_estop) {
  Snapshot snap = snapshot_of_tick(mode, safety);
  snap.frame.bumper_bits = bumpers;
  snap.frame.estop = board_estop;
  const store::Sample sample = stored(sample_of_tick(snap));
  ASSERT_EQ(store::codec::mode_view(sample.mode), mode);

  const proto::Telemetry live = telemetry_of(snap, std::nullopt, false);
  const proto::Telemetry exported = tick_telemetry(tick_record_of(sample));
  const std::string what(mode);
  expect_same_fields(proto::to_json(live), proto::to_json(exported), what);
  EXPECT_EQ(live, exported) << what;
}

TEST(TickTelemetry, LiveAndExportAgreeWhileDriving) {
  expect_paths_agree("teleop", SafetyState::normal, 0, false);
  expect_paths_agree("autonomous", SafetyState::normal, 0, false);
}

// The tick a bumper stops the robot: the frame was read before the stop, so
// its estop bit is still clear, but the daemon is in estop. Both must say
// estop (PROTOCOL.md section 8: motor power cut, latched).
TEST(TickTelemetry, LiveAndExportAgreeInEstopWhenTheFrameDoesNotSaySo) {
  expect_paths_agree("estop", SafetyState::estop, 0b010, false);
  const Snapshot snap = snapshot_of_tick("estop", SafetyState::estop);
  EXPECT_TRUE(tick_telemetry(tick_record_of(stored(sample_of_tick(snap)))).estop);
  expect_paths_agree("estop", SafetyState::estop, 0, true);
  expect_paths_agree("idle", SafetyState::normal, 0, true);  // the board's own estop bit, in idle
}

// The same with the real supervisor: the snapshot it publishes and the
// sample it hands to the store, on the tick a bumper is hit.
TEST(TickTelemetry, TheSupervisorsSnapshotAndSampleGiveTheSameTelemetry) {
  struct Capture final : store::SampleSink {
    bool offer(const store::Sample& s) noexcept override {
      last = s;
      return true;
    }
    store::Sample last;
  } capture;
  testing::Harness h(Config{}, &capture);
  ASSERT_TRUE(h.started);
  constexpr std::uint64_t kOperator = 7;
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
  h.tick();
  ASSERT_TRUE(h.drive(kOperator, 2, 0.6, 0.6));
  h.tick();
  h.robot.next_frame.bumper_bits = 0b100;
  h.tick();
  const Snapshot& snap = h.supervisor->snapshot();
  ASSERT_EQ(snap.safety, SafetyState::estop);
  ASSERT_FALSE(snap.frame.estop);  // read before the stop latched the board
  // Only the fields a sample keeps: the live-only ones (neutral_required, ...) differ by design.
  const Json live = proto::to_json(tick_telemetry(tick_record_of(snap)));
  const Json exported = proto::to_json(tick_telemetry(tick_record_of(capture.last)));
  expect_same_fields(live, exported, "bumper tick");
  EXPECT_TRUE(exported["estop"].get<bool>());
  EXPECT_EQ(proto::to_json(telemetry_of(snap, std::nullopt, false))["estop"], exported["estop"]);
}

}  // namespace
}  // namespace obms
