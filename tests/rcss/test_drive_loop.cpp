// The drive loop against a recording DriveLink (the interface the daemon
// side stands behind), fed by a joystick through a pipe and by a script.
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <csignal>
#include <thread>
#include <vector>

#include "common/clock.hpp"
#include "tests/rcss/teleop_test_config.hpp"
#include "rcss/drive.hpp"
#include "rcss/drive_sources.hpp"
#include "rcss/exit_codes.hpp"
#include "rcss/fleet.hpp"
#include "rcss/monitor.hpp"
#include "rcss/terminal.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using rcss::WheelCommand;

class RecordingLink final : public rcss::DriveLink {
 public:
  common::Result<void> send(const WheelCommand& c) override {
    sent.push_back(c);
    if (fail_after && sent.size() >= *fail_after) return common::fail("disconnected", "link down");
    return {};
  }
  common::Result<void> check(bool& restart) override {
    if (deadman_after && sent.size() == *deadman_after && !deadman_reported) {
      deadman_reported = true;
      restart = true;
    }
    if (stop_after && sent.size() >= *stop_after) return common::fail("robot_stopped", "obms switched to estop");
    return {};
  }
  std::vector<WheelCommand> sent;
  std::optional<std::size_t> fail_after;
  std::optional<std::size_t> stop_after;
  std::optional<std::size_t> deadman_after;
  bool deadman_reported = false;
};

js_event ev(std::uint8_t type, std::uint8_t number, std::int16_t value) {
  js_event e{};
  e.type = type;
  e.number = number;
  e.value = value;
  return e;
}

struct JoystickPipe {
  JoystickPipe() {
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    read_fd = fds[0];
    write_end.reset(fds[1]);
  }
  void put(const js_event& e) const { ASSERT_EQ(::write(write_end.get(), &e, sizeof e), static_cast<ssize_t>(sizeof e)); }
  int read_fd = -1;
  common::UniqueFd write_end;
};

TEST(DriveLoop, JoystickLossSendsStopAndSaysSo) {
  JoystickPipe pipe;
  // Deadman held (live), stick full forward, then the device goes away: all
  // of it is already in the pipe when the loop starts.
  pipe.put(ev(JS_EVENT_BUTTON, 4, 1));
  rcss::JoystickSource source(rcss::JoystickReader(common::UniqueFd(pipe.read_fd), "pipe"), rcss::JoystickBinding{},
                              rcss::test::teleop_test_config());
  RecordingLink link;
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(100ms);
    pipe.put(ev(JS_EVENT_AXIS, 1, -32767));
    std::this_thread::sleep_for(200ms);
    pipe.write_end.reset();
  });
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  ASSERT_TRUE(out.error);
  EXPECT_EQ(out.error->code, "joystick");
  EXPECT_EQ(out.error->message, "joystick pipe lost: end of file; stop sent");
  EXPECT_EQ(rcss::exit_code_for(*out.error), rcss::ExitCode::device_lost);
  ASSERT_GE(link.sent.size(), 3u);
  EXPECT_TRUE(link.sent.front().is_zero());  // neutral first
  bool moved = false;
  for (const auto& c : link.sent) moved = moved || c.left_rad_s == 6.25;
  EXPECT_TRUE(moved);
  EXPECT_TRUE(link.sent.back().is_zero());  // stop last
  EXPECT_TRUE(out.stop_sent);
}

TEST(DriveLoop, DeadmanReleaseSendsZero) {
  JoystickPipe pipe;
  pipe.put(ev(JS_EVENT_BUTTON, 4, 1));
  rcss::JoystickSource source(rcss::JoystickReader(common::UniqueFd(pipe.read_fd), "pipe"), rcss::JoystickBinding{},
                              rcss::test::teleop_test_config());
  RecordingLink link;
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(50ms);
    pipe.put(ev(JS_EVENT_AXIS, 1, -32767));
    std::this_thread::sleep_for(150ms);
    pipe.put(ev(JS_EVENT_BUTTON, 4, 0));  // released, stick still pushed
    std::this_thread::sleep_for(150ms);
    pipe.write_end.reset();
  });
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  // After the last full-speed command, every command is zero.
  std::size_t last_moving = 0;
  for (std::size_t i = 0; i < link.sent.size(); ++i) {
    if (!link.sent[i].is_zero()) last_moving = i;
  }
  ASSERT_GT(last_moving, 0u);
  ASSERT_GT(link.sent.size(), last_moving + 2);  // zero was resent while released
  for (std::size_t i = last_moving + 1; i < link.sent.size(); ++i) EXPECT_TRUE(link.sent[i].is_zero());
}

// ---- evdev (issue 15): the same loop, struct input_event frames ----

struct EvdevPipe {
  EvdevPipe() {
    int fds[2];
    EXPECT_EQ(::pipe(fds), 0);
    read_fd = fds[0];
    write_end.reset(fds[1]);
  }
  void put(std::uint16_t type, std::uint16_t code, std::int32_t value) const {
    input_event e{};
    e.type = type;
    e.code = code;
    e.value = value;
    ASSERT_EQ(::write(write_end.get(), &e, sizeof e), static_cast<ssize_t>(sizeof e));
  }
  void frame(std::uint16_t type, std::uint16_t code, std::int32_t value) const {
    put(type, code, value);
    put(EV_SYN, SYN_REPORT, 0);
  }
  int read_fd = -1;
  common::UniqueFd write_end;
};

rcss::EvdevSource evdev_source(const EvdevPipe& pipe) {
  return rcss::EvdevSource(rcss::EvdevReader(common::UniqueFd(pipe.read_fd), "pipe"), rcss::EvdevBinding{}, rcss::test::teleop_test_config());
}

TEST(DriveLoop, EvdevDeadmanReleaseSendsZeroAndDeviceLossStops) {
  EvdevPipe pipe;
  pipe.frame(EV_KEY, BTN_TL, 1);
  auto source = evdev_source(pipe);
  RecordingLink link;
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(50ms);
    pipe.frame(EV_ABS, ABS_Y, -32768);  // full travel of the default range
    std::this_thread::sleep_for(150ms);
    pipe.frame(EV_KEY, BTN_TL, 0);  // released, stick still pushed
    std::this_thread::sleep_for(150ms);
    pipe.write_end.reset();
  });
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  ASSERT_TRUE(out.error);
  EXPECT_EQ(out.error->code, "joystick");
  EXPECT_EQ(out.error->message, "evdev joystick pipe lost: end of file; stop sent");
  EXPECT_EQ(rcss::exit_code_for(*out.error), rcss::ExitCode::device_lost);
  ASSERT_FALSE(link.sent.empty());
  EXPECT_TRUE(link.sent.front().is_zero());  // neutral first
  std::size_t last_moving = 0;
  for (std::size_t i = 0; i < link.sent.size(); ++i) {
    if (!link.sent[i].is_zero()) last_moving = i;
  }
  ASSERT_GT(last_moving, 0u);
  EXPECT_EQ(link.sent[last_moving].left_rad_s, 6.25);
  ASSERT_GT(link.sent.size(), last_moving + 2);  // zero was resent while released
  for (std::size_t i = last_moving + 1; i < link.sent.size(); ++i) EXPECT_TRUE(link.sent[i].is_zero());
  EXPECT_TRUE(out.stop_sent);
}

TEST(DriveLoop, EvdevGarbageWhileDrivingStopsWithAClearError) {
  EvdevPipe pipe;
  pipe.frame(EV_KEY, BTN_TL, 1);
  auto source = evdev_source(pipe);
  RecordingLink link;
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(50ms);
    pipe.frame(EV_ABS, ABS_Y, -32768);  // full travel of the default range
    std::this_thread::sleep_for(150ms);
    pipe.put(0x1d, 0, 0);  // not an event type: a broken device or the wrong file
  });
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  ASSERT_TRUE(out.error);
  EXPECT_EQ(out.error->code, "joystick");
  EXPECT_EQ(out.error->message,
            "evdev joystick pipe lost: garbage record 5 (unknown event type: type 29 code 0 value 0), "
            "not a working evdev device; stop sent");
  bool moved = false;
  for (const auto& c : link.sent) moved = moved || c.left_rad_s == 6.25;
  EXPECT_TRUE(moved);
  ASSERT_FALSE(link.sent.empty());
  EXPECT_TRUE(link.sent.back().is_zero());
  EXPECT_TRUE(out.stop_sent);
}

TEST(DriveLoop, EvdevSynDroppedWhileDrivingSendsZero) {
  EvdevPipe pipe;
  pipe.frame(EV_KEY, BTN_TL, 1);
  auto source = evdev_source(pipe);
  RecordingLink link;
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(50ms);
    pipe.frame(EV_ABS, ABS_Y, -32768);  // full travel of the default range
    std::this_thread::sleep_for(150ms);
    pipe.put(EV_SYN, SYN_DROPPED, 0);
    pipe.put(EV_SYN, SYN_REPORT, 0);  // resynced; the stale press does not count
    std::this_thread::sleep_for(150ms);
    pipe.write_end.reset();
  });
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  std::size_t last_moving = 0;
  for (std::size_t i = 0; i < link.sent.size(); ++i) {
    if (!link.sent[i].is_zero()) last_moving = i;
  }
  ASSERT_GT(last_moving, 0u);
  ASSERT_GT(link.sent.size(), last_moving + 2);  // zero resent while the stale press is held
  for (std::size_t i = last_moving + 1; i < link.sent.size(); ++i) EXPECT_TRUE(link.sent[i].is_zero());
  ASSERT_TRUE(out.error);  // then the device went away
}

TEST(JoystickApi, PickedByTheDeviceName) {
  EXPECT_EQ(rcss::choose_joystick_api("/dev/input/event5", std::nullopt), rcss::JoystickApi::evdev);
  EXPECT_EQ(rcss::choose_joystick_api("/dev/input/js0", std::nullopt), rcss::JoystickApi::js);
  EXPECT_EQ(rcss::choose_joystick_api("/tmp/pipes/event12", std::nullopt), rcss::JoystickApi::evdev);
  // Neither name: a node that is not evdev (here /dev/null) keeps the js API.
  EXPECT_EQ(rcss::choose_joystick_api("/dev/null", std::nullopt), rcss::JoystickApi::js);
  EXPECT_EQ(rcss::choose_joystick_api("/tmp/eventful", std::nullopt), rcss::JoystickApi::js);
  EXPECT_EQ(rcss::choose_joystick_api("/dev/input/js0", rcss::JoystickApi::evdev), rcss::JoystickApi::evdev);
}

TEST(DriveLoop, DaemonDeadmanRequiresAFreshPress) {
  JoystickPipe pipe;
  pipe.put(ev(JS_EVENT_BUTTON, 4, 1));
  rcss::JoystickSource source(rcss::JoystickReader(common::UniqueFd(pipe.read_fd), "pipe"), rcss::JoystickBinding{},
                              rcss::test::teleop_test_config());
  RecordingLink link;
  link.deadman_after = 4;  // the daemon reports its deadman after 4 commands
  common::SteadyClock clock;
  std::thread writer([&] {
    std::this_thread::sleep_for(30ms);
    pipe.put(ev(JS_EVENT_AXIS, 1, -32767));
    std::this_thread::sleep_for(400ms);
    pipe.write_end.reset();
  });
  (void)rcss::run_drive(source, link, clock, {}, nullptr);
  writer.join();
  ASSERT_TRUE(link.deadman_reported);
  // Held and pushed all along, but after the deadman report nothing moves.
  for (std::size_t i = 4; i < link.sent.size(); ++i) EXPECT_TRUE(link.sent[i].is_zero()) << i;
}

TEST(DriveLoop, ScriptedCommandForItsDurationThenStop) {
  rcss::ScriptedSource source({2.0, 3.0}, 300ms);
  RecordingLink link;
  common::SteadyClock clock;
  const auto start = clock.now();
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  const auto took = clock.now() - start;
  EXPECT_FALSE(out.error);
  EXPECT_GE(took, common::Duration(300ms));
  ASSERT_GE(link.sent.size(), 3u);
  EXPECT_TRUE(link.sent.front().is_zero());
  EXPECT_EQ(link.sent[1], (WheelCommand{2.0, 3.0}));
  EXPECT_TRUE(link.sent.back().is_zero());
  // 300 ms at 20 Hz: the command itself went out about 6 times.
  std::size_t commands = 0;
  for (const auto& c : link.sent) commands += c == WheelCommand{2.0, 3.0} ? 1 : 0;
  EXPECT_GE(commands, 5u);
  EXPECT_LE(commands, 8u);
}

TEST(DriveLoop, LinkErrorEndsTheDriveWithoutRetrying) {
  rcss::ScriptedSource source({1.0, 1.0}, 5s);
  RecordingLink link;
  link.fail_after = 3;
  common::SteadyClock clock;
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  ASSERT_TRUE(out.error);
  EXPECT_EQ(out.error->code, "disconnected");
  EXPECT_EQ(link.sent.size(), 3u);
}

TEST(DriveLoop, RobotStoppedByTheDaemonEndsTheDrive) {
  rcss::ScriptedSource source({1.0, 1.0}, 5s);
  RecordingLink link;
  link.stop_after = 2;
  common::SteadyClock clock;
  const auto out = rcss::run_drive(source, link, clock, {}, nullptr);
  ASSERT_TRUE(out.error);
  EXPECT_EQ(rcss::exit_code_for(*out.error), rcss::ExitCode::robot_stopped);
  EXPECT_EQ(link.sent.size(), 2u);  // nothing sent after the daemon stopped it
}

TEST(DriveLoop, TerminatingSignalSendsStopAndIsReported) {
  auto watch = rcss::SignalWatch::install();
  ASSERT_TRUE(watch.ok());
  rcss::ScriptedSource source({1.0, 1.0}, 10s);
  RecordingLink link;
  common::SteadyClock clock;
  std::thread killer([] {
    std::this_thread::sleep_for(100ms);
    ::kill(::getpid(), SIGTERM);
  });
  const auto out = rcss::run_drive(source, link, clock, {}, watch->get());
  killer.join();
  EXPECT_EQ(out.signal, SIGTERM);
  EXPECT_FALSE(out.error);
  ASSERT_FALSE(link.sent.empty());
  EXPECT_TRUE(link.sent.back().is_zero());
}

TEST(ExitCodes, ErrorsMapToDocumentedStatuses) {
  using rcss::ExitCode;
  const auto code = [](const char* c) { return rcss::exit_code_for({c, ""}); };
  EXPECT_EQ(code("connect_failed"), ExitCode::connect_failed);
  EXPECT_EQ(code("auth_failed"), ExitCode::auth_refused);
  EXPECT_EQ(code("token"), ExitCode::auth_refused);
  EXPECT_EQ(code("lease_held"), ExitCode::lease_held);
  EXPECT_EQ(code("lease_lost"), ExitCode::lease_held);
  EXPECT_EQ(code("illegal_transition"), ExitCode::refused);
  EXPECT_EQ(code("wrong_mode"), ExitCode::refused);
  EXPECT_EQ(code("disconnected"), ExitCode::link_lost);
  // A peer that is not obms fails the handshake: README says 3, not 7.
  EXPECT_EQ(code("not_obms"), ExitCode::connect_failed);
  EXPECT_EQ(code("joystick"), ExitCode::device_lost);
  EXPECT_EQ(code("robot_stopped"), ExitCode::robot_stopped);
  EXPECT_EQ(code("usage"), ExitCode::usage);
  EXPECT_EQ(code("config"), ExitCode::usage);
  EXPECT_EQ(code("internal"), ExitCode::internal);
  EXPECT_EQ(code("something_new"), ExitCode::internal);
}

TEST(MonitorView, FrameShowsEveryFieldAndRedrawsInPlace) {
  rcss::MonitorFrame f;
  f.address = "robot:7411";
  f.link_up = true;
  f.latency_s = 0.0012;
  f.sonar_angles_deg = {-90, 0, 90};
  f.sonar_max_m = {3.0, 3.0, 3.0};
  proto::Telemetry t;
  t.mode = "teleop";
  t.learning = true;
  t.units = 35;
  t.sonar_m = {3.0, 1.5, 0.0};
  t.wheel_cmd_rad_s = {2.0, 2.4};
  t.wheel_meas_rad_s = {1.98, 2.37};
  t.estop = false;
  t.operator_info = proto::OperatorInfo{3, "rcss:op@laptop"};
  t.truth = proto::PlanarPose{1.2, -0.35, -12.0};
  f.telemetry = t;
  const std::string s = rcss::render_frame(f, true);
  EXPECT_EQ(s.rfind("\x1b[H", 0), 0u);  // cursor home: redraw in place
  for (const char* field : {"link up", "latency 1.2 ms", "mode teleop", "learning on", "units 35",
                            "EMERGENCY STOP no", "operator rcss:op@laptop (client 3)", "commanded L +2.00 R +2.40",
                            "measured L +1.98 R +2.37", "x +1.20 m", "-90 deg", "\x1b[K"}) {
    EXPECT_NE(s.find(field), std::string::npos) << field;
  }
  EXPECT_NE(s.find(" 1.50 |###############...............|"), std::string::npos) << s;
  EXPECT_NE(s.find(" 3.00 |##############################|"), std::string::npos) << s;
  EXPECT_NE(s.find(" 0.00 |..............................|"), std::string::npos) << s;
  const std::string plain = rcss::render_frame(f, false);
  EXPECT_EQ(plain.find('\x1b'), std::string::npos);
}

TEST(MonitorView, ShowsTheRecordingSessionAndAReplayInProgress) {
  rcss::MonitorFrame f;
  f.address = "robot:7411";
  f.link_up = true;
  proto::Telemetry t;
  t.mode = "replay";
  f.telemetry = t;
  EXPECT_NE(rcss::render_frame(f, false).find("recording off (no database)"), std::string::npos);
  f.telemetry->has_store = true;
  EXPECT_NE(rcss::render_frame(f, false).find("recording no open session"), std::string::npos);
  f.telemetry->session_id = 12;
  f.telemetry->replay = proto::ReplayInfo{4, 1203, 60.15, "teleop", 2.0, 1200, 2400};
  const std::string s = rcss::render_frame(f, false);
  EXPECT_NE(s.find("recording session 12"), std::string::npos) << s;
  EXPECT_NE(s.find("REPLAY of session 4   sample 1200/2400 (50 %)   recorded t 60.15 s tick 1203 mode teleop   rate 2x"),
            std::string::npos)
      << s;
  f.telemetry->replay->rate = 0.0;
  EXPECT_NE(rcss::render_frame(f, false).find("rate one sample per tick"), std::string::npos);
  f.telemetry->replay.reset();
  EXPECT_EQ(rcss::render_frame(f, false).find("REPLAY"), std::string::npos);
}

TEST(MonitorView, LinkDownAndNoTelemetry) {
  rcss::MonitorFrame f;
  f.address = "robot:7411";
  f.link_note = "connection refused; retry in 2.0 s";
  const std::string s = rcss::render_frame(f, false);
  EXPECT_NE(s.find("link DOWN  (connection refused; retry in 2.0 s)"), std::string::npos) << s;
  EXPECT_NE(s.find("waiting for telemetry"), std::string::npos);
}

// Issue 27: what obms (or anyone on the broker) sends is shown escaped;
// the only control sequences in a frame are the view's own.
TEST(MonitorView, PeerTextIsEscaped) {
  rcss::MonitorFrame f;
  f.address = "robot:7411";
  f.link_up = true;
  f.link_note = "obms said \x1b]0;owned\x07";
  proto::Telemetry t;
  t.mode = "teleop\x1b[2J";
  t.fault = "board\nFORGED line";
  t.operator_info = proto::OperatorInfo{3, "eve\x1b[31m"};
  f.telemetry = t;
  const std::string s = rcss::render_frame(f, true);
  std::string stripped = s;
  for (const char* own : {"\x1b[H", "\x1b[K", "\x1b[J"}) {
    for (auto at = stripped.find(own); at != std::string::npos; at = stripped.find(own)) stripped.erase(at, 3);
  }
  EXPECT_EQ(stripped.find('\x1b'), std::string::npos) << s;
  EXPECT_EQ(stripped.find('\x07'), std::string::npos) << s;
  for (const char* shown : {"mode teleop\\x1b[2J", "FAULT board\\nFORGED line", "operator eve\\x1b[31m (client 3)",
                            "(obms said \\x1b]0;owned\\x07)"}) {
    EXPECT_NE(s.find(shown), std::string::npos) << shown << "\n" << s;
  }
}

TEST(FleetTable, BrokerTextIsEscaped) {
  std::vector<rcss::FleetEntry> fleet;
  fleet.push_back({"r1\x1b[2J", proto::Json{{"state", "online"}, {"mode", "idle\r"}, {"operator", "eve\n"}}, 1.0});
  const std::string table = rcss::fleet_table(fleet);
  EXPECT_EQ(table.find('\x1b'), std::string::npos) << table;
  EXPECT_EQ(table.find('\r'), std::string::npos) << table;
  EXPECT_NE(table.find("r1\\x1b[2J"), std::string::npos) << table;
  EXPECT_NE(table.find("idle\\r"), std::string::npos) << table;
  EXPECT_NE(table.find("eve\\n"), std::string::npos) << table;
  EXPECT_EQ(std::count(table.begin(), table.end(), '\n'), 2) << "a header and one robot";
}

// rcss monitor --broker labelled every sonar "+0 deg": the MQTT status
// carried no sonar geometry and the frame defaulted missing angles to 0.
TEST(BrokerMonitor, SonarAnglesComeFromTheRobotsStatus) {
  // The status obms publishes (proto/MQTT.md), the paper's 7 front sonars.
  const auto status = proto::Json::parse(R"({"name":"r1","state":"online","mode":"idle",
      "robot":{"sonar_angles_deg":[-90,-60,-30,0,30,60,90],"sonar_max_m":[3,3,3,3,3,3,2]}})");
  rcss::MonitorFrame f;
  f.link_up = true;
  proto::Telemetry t;
  t.mode = "idle";
  t.sonar_m = {1, 1, 1, 1, 1, 1, 1};
  f.telemetry = t;
  rcss::apply_robot_geometry(status, f);
  ASSERT_EQ(f.sonar_angles_deg.size(), 7u);
  const std::string s = rcss::render_frame(f, false);
  for (const char* label : {"  -90 deg  1.00 |##########", "  -30 deg ", "   +0 deg ", "  +60 deg ", "  +90 deg  1.00 |###############"}) {
    EXPECT_NE(s.find(label), std::string::npos) << label << "\n" << s;
  }
  // The offline status has no geometry: what the online one said stays.
  rcss::apply_robot_geometry(proto::Json::parse(R"({"name":"r1","state":"offline","reason":"lost"})"), f);
  EXPECT_EQ(f.sonar_angles_deg.size(), 7u);
}

TEST(BrokerMonitor, UnknownSonarAnglesAreNotShownAsZero) {
  rcss::MonitorFrame f;
  proto::Telemetry t;
  t.sonar_m = {1, 2};
  f.telemetry = t;
  const std::string s = rcss::render_frame(f, false);
  EXPECT_EQ(s.find("+0 deg"), std::string::npos) << s;
  EXPECT_NE(s.find("      ? deg  1.00 |"), std::string::npos) << s;
}

// Issue 27: rcss's --tls-key is a secret like the others.
TEST(BrokerMonitor, TlsKeyReadableByOthersIsRefusedBeforeConnecting) {
  obms_test::TempDir dir("rcss-fleet");
  rcss::BrokerOptions o;
  o.port = 1;  // never reached
  o.tls_ca_file = dir.write("ca.pem", "x\n");
  o.tls_cert_file = dir.write("c.pem", "x\n");
  o.tls_key_file = dir.write("c.key", "x\n", 0644);
  auto r = rcss::read_fleet(o, 0.1);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "usage");
  EXPECT_EQ(r.error().message, "--tls-key: " + o.tls_key_file + " is readable by group or others (mode 0644); run: chmod 600 " +
                                   o.tls_key_file);
}

TEST(Backoff, DoublesUpToTheCapAndResets) {
  rcss::Backoff b(500ms, 3s);
  EXPECT_EQ(b.next(), common::Duration(500ms));
  EXPECT_EQ(b.next(), common::Duration(1s));
  EXPECT_EQ(b.next(), common::Duration(2s));
  EXPECT_EQ(b.next(), common::Duration(3s));
  EXPECT_EQ(b.next(), common::Duration(3s));
  b.reset();
  EXPECT_EQ(b.next(), common::Duration(500ms));
}

}  // namespace

// Issue 30: the operator sees the battery in rcss monitor and rcss fleet.
TEST(BatteryDisplay, MonitorShowsChargeVoltageAndTheLevelToActOn) {
  rcss::MonitorFrame f;
  f.link_up = true;
  proto::Telemetry t;
  t.mode = "teleop";
  proto::BatteryInfo b;
  b.level = "critical";
  b.voltage_v = 25.31;
  b.current_a = 1.62;
  b.charge = 0.093;
  b.remaining_s = 0.0;
  b.reason = "battery charge 9 % below the critical level 10 %";
  t.battery = b;
  f.telemetry = t;
  const std::string s = rcss::render_frame(f, false);
  EXPECT_NE(s.find("battery ** critical **  9 %  25.31 V  1.62 A  0 min to critical"), std::string::npos) << s;
}

TEST(BatteryDisplay, FleetTableHasABatteryColumn) {
  std::vector<rcss::FleetEntry> fleet;
  fleet.push_back({"r1", proto::Json::parse(R"({"state":"online","mode":"autonomous","battery":{"level":"warning","charge_percent":23}})"), 1.0});
  fleet.push_back({"r2", proto::Json::parse(R"({"state":"online","mode":"idle","battery":null})"), 1.0});
  const std::string table = rcss::fleet_table(fleet);
  EXPECT_NE(table.find("battery"), std::string::npos) << table;
  EXPECT_NE(table.find("23% WARNING"), std::string::npos) << table;
}
