// Replay fidelity: samples recorded through the Store come back through the
// replay backend frame for frame and field for field; the rate factor paces
// playback on the caller's clock; CSV export writes every column with units.

#include <gtest/gtest.h>

#include <algorithm>

#include <sstream>

#include "common/clock.hpp"
#include "store/replay_robot.hpp"
#include "store/csv.hpp"
#include "store/robot_json.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using store_test::make_sample;
using obms_test::TempDir;

hal::RobotDescription five_sonar_robot() {
  hal::RobotDescription d;
  d.sonars = {{-60}, {-30}, {0}, {30}, {60}};
  d.wheel_radius_m = 0.09;
  d.extra_sensors = {{"srf08_rear", "m"}, {"battery", "V"}};
  return d;
}

// Records `count` generated samples in one session; returns its id.
store::SessionId record(const std::string& path, std::uint64_t count) {
  auto s = store::Store::open(path);
  EXPECT_TRUE(s.ok());
  if (!s.ok()) return 0;
  store::SessionStart info;
  info.robot_json = store::robot_to_json(five_sonar_robot());
  auto id = (*s)->start_session(info);
  EXPECT_TRUE(id.ok());
  for (std::uint64_t tick = 0; tick < count; ++tick) {
    while (!(*s)->offer(make_sample(tick))) std::this_thread::yield();
  }
  EXPECT_TRUE((*s)->flush().ok());
  return *id;
}

TEST(Replay, FramesEqualWhatWasRecordedAsFastAsPossible) {
  TempDir dir;
  const std::string path = dir.file("replay.db");
  constexpr std::uint64_t kCount = 1500;
  const store::SessionId id = record(path, kCount);
  auto robot = store::ReplayRobot::open(path, id, 0.0);
  ASSERT_TRUE(robot.ok()) << robot.error().message;
  store::ReplayRobot& r = **robot;
  EXPECT_EQ(r.description().sonars.size(), 5u);
  EXPECT_EQ(r.description().wheel_radius_m, 0.09);
  EXPECT_EQ(r.description().extra_sensors[1].unit, "V");
  ASSERT_TRUE(r.configure().ok());
  ASSERT_TRUE(r.activate().ok());
  hal::SensorFrame frame;
  for (std::uint64_t tick = 0; tick < kCount; ++tick) {
    // The loop's own clock does not matter at rate 0.
    ASSERT_EQ(r.read(common::Duration(static_cast<std::int64_t>(tick)), frame), hal::Status::ok) << tick;
    ASSERT_TRUE(r.current_sample().has_value());
    const store::Sample want = make_sample(tick);
    ASSERT_EQ(store_test::sample_difference(*r.current_sample(), want), "") << "tick " << tick;
    store::Sample as_read = want;
    as_read.frame = frame;
    ASSERT_EQ(store_test::sample_difference(as_read, want), "") << "frame of tick " << tick;
    EXPECT_EQ(r.write({1.0, -1.0}), hal::Status::ok);
  }
  EXPECT_EQ(r.read(0ns, frame), hal::Status::deactivate);
  EXPECT_TRUE(r.finished());
  EXPECT_EQ(r.played(), kCount);
  EXPECT_EQ(r.skipped(), 0u);
  EXPECT_EQ(r.last_command().left_rad_s, 1.0);
  ASSERT_TRUE(r.deactivate().ok());
  EXPECT_EQ(r.last_command().left_rad_s, 0.0);
}

TEST(Replay, RateFactorPacesPlaybackOnTheCallersClock) {
  TempDir dir;
  const std::string path = dir.file("rate.db");
  const store::SessionId id = record(path, 200);  // 1 ms apart
  for (const double rate : {1.0, 2.0, 0.5}) {
    SCOPED_TRACE("rate " + std::to_string(rate));
    auto robot = store::ReplayRobot::open(path, id, rate);
    ASSERT_TRUE(robot.ok());
    store::ReplayRobot& r = **robot;
    ASSERT_TRUE(r.configure().ok());
    common::SimClock clock;
    clock.advance(3s);  // the caller's clock need not start at zero
    hal::SensorFrame frame;
    ASSERT_EQ(r.read(clock.now(), frame), hal::Status::ok);
    EXPECT_EQ(r.current_sample()->tick, 0u);
    clock.advance(10ms);
    ASSERT_EQ(r.read(clock.now(), frame), hal::Status::ok);
    const auto want_tick = static_cast<std::uint64_t>(10.0 * rate);
    EXPECT_EQ(r.current_sample()->tick, want_tick);
    EXPECT_EQ(frame.t, make_sample(want_tick).frame.t);  // recorded time, not the caller's
    EXPECT_EQ(r.skipped(), want_tick - 1);
    // Nothing new due yet: the same frame again.
    ASSERT_EQ(r.read(clock.now(), frame), hal::Status::ok);
    EXPECT_EQ(r.current_sample()->tick, want_tick);
    clock.advance(10s);
    ASSERT_EQ(r.read(clock.now(), frame), hal::Status::ok);
    EXPECT_EQ(r.current_sample()->tick, 199u);
    EXPECT_EQ(r.read(clock.now(), frame), hal::Status::deactivate);
    EXPECT_EQ(frame.t, make_sample(199).frame.t);
  }
}

TEST(Replay, BadRequestsGiveClearErrors) {
  TempDir dir;
  const std::string path = dir.file("bad.db");
  const store::SessionId id = record(path, 3);
  auto negative = store::Replayer::open(path, id, -1.0);
  ASSERT_FALSE(negative.ok());
  EXPECT_EQ(negative.error().code, "bad_rate");
  auto missing = store::ReplayRobot::open(path, id + 5, 1.0);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, "no_session");
  EXPECT_NE(missing.error().message.find(path), std::string::npos);
  auto no_file = store::ReplayRobot::open(dir.file("absent.db"), 1, 1.0);
  ASSERT_FALSE(no_file.ok());
  EXPECT_EQ(no_file.error().code, "db_cantopen");
}

TEST(CsvExport, WritesAHeaderWithUnitsAndEveryValueExactly) {
  TempDir dir;
  const std::string path = dir.file("csv.db");
  const store::SessionId id = record(path, 40);
  std::ostringstream out;
  auto rows = store::export_csv(path, id, out);
  ASSERT_TRUE(rows.ok()) << rows.error().message;
  EXPECT_EQ(*rows, 40u);
  std::istringstream in(out.str());
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("session,tick,t_s [s],mode,learning,sonar_0 [m],", 0), 0u) << header;
  EXPECT_NE(header.find("sonar_6 [m],compass [deg]"), std::string::npos);
  EXPECT_NE(header.find(",op_left [rad/s],"), std::string::npos);
  EXPECT_NE(header.find(",units"), std::string::npos);
  // Schema 5: what the network was taught, last (empty cells: these samples taught nothing).
  EXPECT_NE(header.find(",pose_heading [rad],taught_left [rad/s],taught_right [rad/s],"), std::string::npos) << header;
  // Schema 6: the battery, last.
  EXPECT_TRUE(header.ends_with(",taught_right [rad/s],battery_present,battery_voltage [V],battery_current [A],"
                               "battery_charge [1],battery_temperature [degC]"))
      << header;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 40u);
  for (const std::string& line : lines) {
    ASSERT_EQ(std::count(line.begin(), line.end(), ','), std::count(header.begin(), header.end(), ',')) << line;
  }
  // Row of tick 3: truth absent (tick % 3 == 0), operator absent (odd tick).
  std::vector<std::string> cells;
  std::stringstream row(lines[3]);
  for (std::string c; std::getline(row, c, ',');) cells.push_back(c);
  const store::Sample want = make_sample(3);
  EXPECT_EQ(cells[0], std::to_string(id));
  EXPECT_EQ(cells[1], "3");
  EXPECT_EQ(cells[3], "teleop");
  EXPECT_EQ(cells[4], "0");
  EXPECT_EQ(std::stod(cells[5]), want.frame.sonar_range_m[0]);  // shortest text reads back exactly
  EXPECT_EQ(std::stod(cells[12]), want.frame.compass_heading_deg);
  const std::size_t truth_x = 5 + 7 + 12 + 2;  // after the fixed, sonar, frame and 2 extra columns
  EXPECT_EQ(cells[truth_x], "");
  EXPECT_EQ(cells[truth_x + 3], "");  // op_left
  EXPECT_EQ(std::stod(cells[truth_x + 5]), want.wheel_cmd.left_rad_s);
  // Tick 3 has a battery with its temperature; tick 5 none (empty readings).
  ASSERT_TRUE(want.frame.battery.present && want.frame.battery.temperature_c);
  const std::size_t battery = cells.size() - 5;
  EXPECT_EQ(cells[battery], "1");
  EXPECT_EQ(std::stod(cells[battery + 1]), want.frame.battery.voltage_v);
  EXPECT_EQ(std::stod(cells[battery + 2]), want.frame.battery.current_a);
  EXPECT_EQ(std::stod(cells[battery + 3]), want.frame.battery.charge_fraction);
  EXPECT_EQ(std::stod(cells[battery + 4]), *want.frame.battery.temperature_c);
  EXPECT_TRUE(lines[5].ends_with(",0,,,,")) << lines[5];
  auto missing = store::export_csv(path, id + 1, out);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.error().code, "no_session");
}

}  // namespace
