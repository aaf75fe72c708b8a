// rcss end to end: the real rcss binary against the real obms binary on the
// simulated backend, through the real TCP server, each test with its own
// daemon on an ephemeral port.
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <linux/input.h>
#include <linux/joystick.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <thread>
#include <functional>

#include "e2e_support.hpp"
#include "tests/support/eventually.hpp"

namespace {

using namespace rcss_e2e;
using proto::Telemetry;

constexpr double kWheelRadius = 0.08;  // [m] the sim robot's (welcome.robot)
constexpr double kPi = 3.14159265358979323846;

struct E2e : ::testing::Test {
  void SetUp() override {
    daemon = std::make_unique<Daemon>(dir);
    ASSERT_TRUE(daemon->ok()) << "obms did not start:\n" << daemon->log();
    monitor = watch(*daemon);
    ASSERT_NE(monitor, nullptr);
  }
  RunResult rcss(std::vector<std::string> args, std::chrono::milliseconds timeout = 15s,
                 std::map<std::string, std::string> env = {}) {
    return run_rcss(dir, *daemon, std::move(args), timeout, std::move(env));
  }
  Telemetry latest() {
    monitor->clear_telemetry();
    auto t = monitor->next_telemetry(2s);
    EXPECT_TRUE(t.has_value());
    return t.value_or(Telemetry{});
  }
  nlohmann::json status_json() {
    const auto r = rcss({"status", "--json"});
    EXPECT_EQ(r.exit_code, 0) << r.err;
    return nlohmann::json::parse(r.out, nullptr, false);
  }
  // Waits until obms's control loop has seen the last rcss leave (telemetry
  // shows no operator). obms applies "operator lost -> idle" on its next
  // tick, so a control client connecting within that tick may have its
  // set_mode undone (reported to the obms owner); sequential control
  // commands in these tests wait for it.
  void operator_gone() {
    monitor->clear_telemetry();
    EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return !t.operator_info; }, 3s).has_value());
  }
  // Waits until the robot stands still with no operator, looking only at
  // telemetry from now on (older queued messages would predate a drive).
  Telemetry settled() {
    monitor->clear_telemetry();
    auto t = wait_for(*monitor, [](const Telemetry& m) {
      return std::abs(m.wheel_meas_rad_s[0]) < 1e-3 && std::abs(m.wheel_meas_rad_s[1]) < 1e-3 &&
             m.operator_info == std::nullopt;
    }, 5s);
    EXPECT_TRUE(t.has_value());
    return t.value_or(Telemetry{});
  }
  TempDir dir{"rcss-e2e"};
  std::unique_ptr<Daemon> daemon;
  std::unique_ptr<proto::Client> monitor;
};

// One line of the form "rcss: ..." on stderr, nothing else.
void expect_one_error_line(const RunResult& r, const std::string& needle) {
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  EXPECT_EQ(r.err.rfind("rcss: ", 0), 0u) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

TEST_F(E2e, StatusAsMonitorShowsTheMode) {
  const auto r = rcss({"status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("mode"), std::string::npos);
  EXPECT_NE(r.out.find("idle"), std::string::npos);
  const auto j = status_json();
  EXPECT_EQ(j.value("mode", ""), "idle");
  EXPECT_EQ(j["clients"].value("monitor", -1), 2);  // our watcher and this rcss
  EXPECT_EQ(j["clients"].value("control", -1), 0);  // status never takes the lease
}

TEST_F(E2e, CannotConnectIsExitThree) {
  const auto r = rcss({"--connect", "127.0.0.1:1", "status"});
  EXPECT_EQ(r.exit_code, 3);
  expect_one_error_line(r, "cannot connect");
}

// A TCP server on an ephemeral loopback port that is not obms: for each
// connection it reads what the client sends first (hello) and answers with
// `answer(hello)`, then closes (with `keep_open`, it answers each further
// read with `answer` until the client leaves). Serves `connections` clients.
class FakePeer {
 public:
  FakePeer(int connections, std::function<std::string(const std::string&)> answer, bool keep_open = false)
      : answer_(std::move(answer)), keep_open_(keep_open) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(fd_, 4), 0);
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this, connections] {
      for (int i = 0; i < connections; ++i) {
        const int c = ::accept(fd_, nullptr, nullptr);
        if (c < 0) return;
        std::string got;
        char buf[4096];
        // Up to the first newline: the client's hello.
        while (got.find('\n') == std::string::npos) {
          const ssize_t n = ::recv(c, buf, sizeof buf, 0);
          if (n <= 0) break;
          got.append(buf, static_cast<std::size_t>(n));
        }
        const std::string reply = answer_(got);
        if (!reply.empty()) (void)::send(c, reply.data(), reply.size(), MSG_NOSIGNAL);
        if (keep_open_) {
          // Answer every further request line with the same function, until the client leaves.
          for (;;) {
            const ssize_t n = ::recv(c, buf, sizeof buf, 0);
            if (n <= 0) break;
            const std::string more = answer_(std::string(buf, static_cast<std::size_t>(n)));
            if (!more.empty()) (void)::send(c, more.data(), more.size(), MSG_NOSIGNAL);
          }
        }
        ::close(c);
      }
    });
  }
  ~FakePeer() {
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    if (thread_.joinable()) thread_.join();
  }
  [[nodiscard]] std::string address() const { return "127.0.0.1:" + std::to_string(port_); }

 private:
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::function<std::string(const std::string&)> answer_;
  bool keep_open_ = false;
  std::thread thread_;
};

// Issue 27: rcss pointed at a port where something else listens exited 7
// ("link lost"); README's table says a failed handshake is 3.
TEST_F(E2e, PeerThatIsNotObmsIsAHandshakeFailureExitThree) {
  const std::vector<std::pair<std::string, std::string>> peers = {
      {"an HTTP reply", "HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"},
      {"garbage without a newline", std::string("\x16\x03\x01\x00\xa5garbage", 12)},
      {"a close before welcome", ""},
      {"JSON of another protocol", "{\"type\":\"greeting\",\"server\":\"other\"}\n"}};
  for (const auto& [what, reply] : peers) {
    FakePeer peer(1, [reply = reply](const std::string&) { return reply; });
    const auto r = rcss({"--connect", peer.address(), "status"});
    EXPECT_EQ(r.exit_code, 3) << what << ": " << r.err;
    expect_one_error_line(r, "the peer at " + peer.address() + " does not speak the obms protocol");
    EXPECT_EQ(r.err.find('\x16'), std::string::npos) << "the peer's bytes are escaped: " << r.err;
  }
}

// Issue 27: text from the wire is escaped in rcss's output. A fake obms (it
// replays the real daemon's welcome) answers status with a name and a mode
// full of terminal control sequences.
TEST_F(E2e, StatusEscapesTextFromTheWire) {
  const std::string welcome = monitor->welcome().raw.dump() + "\n";
  FakePeer peer(1, [welcome](const std::string& got) -> std::string {
    if (got.find("\"hello\"") != std::string::npos) return welcome;
    auto req = nlohmann::json::parse(got.substr(0, got.find('\n')), nullptr, false);
    if (!req.is_object() || !req.contains("id")) return {};
    nlohmann::json result{{"mode", "idle\x1b[2J\x1b]0;pwned\x07"},
                          {"operator", {{"client_id", 3}, {"name", "eve\nrcss: forged line"}}},
                          {"hal", "sim\xc2\x9b" "31m"}};
    return nlohmann::json{{"type", "reply"}, {"id", req["id"]}, {"result", result}}.dump() + "\n";
  }, /*keep_open=*/true);
  const auto r = rcss({"--connect", peer.address(), "status"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find('\x07'), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("\xc2\x9b"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("idle\\x1b[2J\\x1b]0;pwned\\x07"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("eve\\nrcss: forged line (client 3)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("sim\\u009b31m"), std::string::npos) << r.out;
  EXPECT_EQ(line_count(r.out), 3u) << r.out;
  // --json is ASCII-only JSON: the C1 control cannot reach the terminal either.
  FakePeer again(1, [welcome](const std::string& got) -> std::string {
    if (got.find("\"hello\"") != std::string::npos) return welcome;
    auto req = nlohmann::json::parse(got.substr(0, got.find('\n')), nullptr, false);
    if (!req.is_object() || !req.contains("id")) return {};
    return nlohmann::json{{"type", "reply"}, {"id", req["id"]}, {"result", {{"hal", "sim\xc2\x9b" "31m"}}}}.dump() + "\n";
  }, /*keep_open=*/true);
  const auto j = rcss({"--connect", again.address(), "status", "--json"});
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_EQ(j.out, "{\"hal\":\"sim\\u009b31m\"}\n");
}

TEST_F(E2e, RefusedTokenIsExitFour) {
  const std::string wrong = dir.write("wrong.token", "not-the-token\n");
  auto r = rcss({"--token-file", wrong, "learn", "on"});
  EXPECT_EQ(r.exit_code, 4);
  expect_one_error_line(r, "refused the token in " + wrong);
  // No token at all, where the daemon asks for one.
  r = rcss({"learn", "on"}, 15s, {{"RCSS_TOKEN_FILE", ""}});
  EXPECT_EQ(r.exit_code, 4);
  expect_one_error_line(r, "token");
  // A token file others can read is refused before anything is sent.
  const std::string open_file = dir.write("open.token", kControlToken + "\n", 0644);
  r = rcss({"--token-file", open_file, "learn", "on"});
  EXPECT_EQ(r.exit_code, 4);
  expect_one_error_line(r, "chmod 600");
  EXPECT_FALSE(latest().learning);
}

TEST_F(E2e, LearnOnAndOff) {
  auto r = rcss({"learn", "on"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "learning on\n");
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.learning; }, 2s).has_value());
  r = rcss({"learn", "off"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return !t.learning; }, 2s).has_value());
}

TEST_F(E2e, ModeTeleopHoldsTheLeaseThenIdles) {
  const auto r = rcss({"mode", "teleop", "--hold", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("mode teleop (was idle)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("mode idle (hold ended)"), std::string::npos) << r.out;
  EXPECT_EQ(status_json().value("mode", ""), "idle");
  operator_gone();
  const auto idle = rcss({"mode", "idle"});
  EXPECT_EQ(idle.exit_code, 0) << idle.err;
}

TEST_F(E2e, ModeTeleopIsSeenWhileHeld) {
  auto holder = start_rcss(dir, *daemon, {"mode", "teleop", "--hold", "10"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));
  holder->signal(SIGINT);
  ASSERT_TRUE(holder->wait(5s));
  EXPECT_EQ(holder->term_signal(), SIGINT);  // re-raised after going back to idle
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "idle" && !t.operator_info; }, 3s));
}

TEST_F(E2e, AutonomousWithoutAModelIsRefused) {
  const auto r = rcss({"mode", "autonomous", "--hold", "1"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "");
  EXPECT_EQ(status_json().value("mode", ""), "idle");
}

TEST_F(E2e, EstopIllegalModeChangeAndReset) {
  auto r = rcss({"estop"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "emergency stop: mode estop\n");
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "estop" && t.estop; }, 2s));
  operator_gone();
  r = rcss({"mode", "teleop"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "estop");
  operator_gone();
  r = rcss({"drive", "--left", "1", "--right", "1", "--for", "0.3"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "estop");
  operator_gone();
  r = rcss({"reset"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "reset: mode idle\n");
  EXPECT_EQ(status_json().value("mode", ""), "idle");
}

TEST_F(E2e, ScriptedWheelDriveMovesTheRobotAsTheWheelSpeedsPredict) {
  const Telemetry before = settled();
  ASSERT_TRUE(before.truth);
  const auto r = rcss({"drive", "--left", "4", "--right", "4", "--for", "1.5"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("stop sent"), std::string::npos) << r.err;
  const Telemetry after = settled();
  ASSERT_TRUE(after.truth);
  const double dx = after.truth->x_m - before.truth->x_m;
  const double dy = after.truth->y_m - before.truth->y_m;
  const double distance = std::hypot(dx, dy);
  // Nominal: 4 rad/s * 0.08 m * 1.5 s = 0.48 m. The daemon's slew limit
  // (12 rad/s^2) costs ~0.05 m starting and gives it back stopping; the
  // link and the 20 Hz tick add up to a tick either side.
  EXPECT_NEAR(distance, 4.0 * kWheelRadius * 1.5, 0.1) << "moved " << distance << " m";
  // Straight ahead: the start heading is 90 deg (north, +y).
  EXPECT_NEAR(after.truth->heading_deg, before.truth->heading_deg, 3.0);
  EXPECT_GT(dy, 0.35);
  EXPECT_EQ(after.mode, "idle");  // the lease ended with rcss
}

TEST_F(E2e, ScriptedBodyVelocityTurnsAsPredicted) {
  const Telemetry before = settled();
  ASSERT_TRUE(before.truth);
  // Turn in place at 1 rad/s for 1 s: 57.3 degrees counter-clockwise.
  const auto r = rcss({"drive", "--linear", "0", "--angular", "1.0", "--for", "1.0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Telemetry after = settled();
  ASSERT_TRUE(after.truth);
  double turned = after.truth->heading_deg - before.truth->heading_deg;
  if (turned < -180) turned += 360;
  if (turned > 180) turned -= 360;
  EXPECT_NEAR(turned, 180.0 / kPi, 12.0) << "turned " << turned << " deg";
  EXPECT_NEAR(std::hypot(after.truth->x_m - before.truth->x_m, after.truth->y_m - before.truth->y_m), 0.0, 0.03);
}

TEST_F(E2e, ScriptedDriveSendsAtTwentyHertz) {
  // The daemon's deadman (0.5 s) never fires during a 1.2 s scripted drive:
  // commands keep coming although they never change.
  auto drive = start_rcss(dir, *daemon, {"drive", "--left", "2", "--right", "2", "--for", "1.2"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.wheel_cmd_rad_s[0] > 1.9; }, 5s));
  bool deadman = false;
  int moving = 0;
  while (auto t = monitor->next_telemetry(1s)) {
    if (!t->operator_info) break;
    if (t->wheel_cmd_rad_s[0] > 1.9) ++moving;
    deadman = deadman || (t->deadman && t->operator_cmd_rad_s && (*t->operator_cmd_rad_s)[0] > 0);
  }
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 0) << drive->err();
  EXPECT_FALSE(deadman);
  EXPECT_GT(moving, 10);  // ~1 s of ticks at 20 Hz with the command in force
}

TEST_F(E2e, ScriptedDriveValidatesItsArguments) {
  auto r = rcss({"drive", "--left", "1", "--for", "1"});
  EXPECT_EQ(r.exit_code, 2);
  expect_one_error_line(r, "--left and --right");
  r = rcss({"drive", "--left", "1", "--right", "1"});
  EXPECT_EQ(r.exit_code, 2);
  expect_one_error_line(r, "--for");
  r = rcss({"drive", "--left", "1", "--right", "1", "--linear", "1", "--for", "1"});
  EXPECT_EQ(r.exit_code, 2);
  r = rcss({"drive", "--left", "1", "--right", "1", "--for", "-1"});
  EXPECT_EQ(r.exit_code, 2);
  // Keyboard drive without a terminal: refused before taking the lease.
  r = rcss({"drive"});
  EXPECT_EQ(r.exit_code, 2);
  expect_one_error_line(r, "terminal");
}

TEST_F(E2e, SecondOperatorIsRefusedWhileTheLeaseIsHeld) {
  auto holder = start_rcss(dir, *daemon, {"--name", "first-operator", "mode", "teleop", "--hold", "20"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info && t.mode == "teleop"; }, 5s));
  auto r = rcss({"--name", "second-operator", "learn", "on"});
  EXPECT_EQ(r.exit_code, 5);
  expect_one_error_line(r, "first-operator");
  r = rcss({"--name", "second-operator", "drive", "--left", "1", "--right", "1", "--for", "0.5"});
  EXPECT_EQ(r.exit_code, 5);
  // Watching still works.
  r = rcss({"status"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("first-operator"), std::string::npos) << r.out;
  // Taking over (the daemon allows it): the first operator is told and exits.
  r = rcss({"--name", "second-operator", "--takeover", "learn", "on"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(holder->wait(5s));
  EXPECT_EQ(holder->exit_code(), 5);
  EXPECT_NE(holder->err().find("lease was taken by 'second-operator'"), std::string::npos) << holder->err();
}

// Issue 26, bug 1: alice holds teleop; bob takes over and drives. The
// takeover's own "teleop -> idle (operator_lost)" event reaches bob before
// the reply to his set_mode teleop, and alice's rcss exits on lease_lost:
// neither may end bob's drive.
TEST_F(E2e, ATakeoverDriveSurvivesTheOldHoldersExit) {
  auto alice = start_rcss(dir, *daemon, {"--name", "alice", "mode", "teleop", "--hold", "20"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info && t.mode == "teleop"; }, 5s));
  const auto r = rcss({"--name", "bob", "--takeover", "drive", "--linear", "0.1", "--angular", "0", "--for", "1.5"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(alice->wait(5s));
  EXPECT_EQ(alice->exit_code(), 5);
  EXPECT_NE(alice->err().find("lease was taken by 'bob'"), std::string::npos) << alice->err();
}

TEST_F(E2e, MonitorMayEstopWhileSomeoneElseDrives) {
  auto drive = start_rcss(dir, *daemon, {"drive", "--left", "1", "--right", "1", "--for", "20"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info && t.wheel_cmd_rad_s[0] > 0.5; }, 5s));
  const auto r = rcss({"estop"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 9);
  EXPECT_NE(drive->err().find("estop"), std::string::npos) << drive->err();
  EXPECT_EQ(line_count(drive->err()), 1u) << drive->err();
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.wheel_cmd_rad_s[0] == 0.0 && t.estop; }, 2s));
}

TEST_F(E2e, ModelSaveInfoResetLoad) {
  ASSERT_EQ(rcss({"learn", "on"}).exit_code, 0);
  operator_gone();
  // Driving with learning on teaches the network something.
  auto r = rcss({"drive", "--left", "3", "--right", "2", "--for", "1.0"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = rcss({"model", "info", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto info = nlohmann::json::parse(r.out, nullptr, false);
  const int units = info.value("units", 0);
  ASSERT_GT(units, 0) << r.out;
  r = rcss({"model", "save", "e2e.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("saved " + std::to_string(units) + " units to"), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(daemon->model_dir() + "/e2e.json"));
  r = rcss({"model", "reset"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("units 0 ", 0), 0u) << r.out;
  r = rcss({"model", "load", "e2e.json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("units " + std::to_string(units) + " ", 0), 0u) << r.out;
  r = rcss({"model", "info"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("units " + std::to_string(units) + " ", 0), 0u) << r.out;
  // A name the daemon refuses, and one that does not exist: one line each.
  r = rcss({"model", "load", "../etc/passwd"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "");
  r = rcss({"model", "load", "missing.json"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "missing.json");
}

TEST_F(E2e, AutonomousWithAModelAndAnInterventionDrive) {
  ASSERT_EQ(rcss({"learn", "on"}).exit_code, 0);
  operator_gone();
  auto r = rcss({"drive", "--left", "2", "--right", "2", "--for", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  ASSERT_EQ(rcss({"learn", "off"}).exit_code, 0);
  operator_gone();
  r = rcss({"mode", "autonomous", "--hold", "0.3"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  EXPECT_NE(r.out.find("mode autonomous (was idle)"), std::string::npos) << r.out;
  // Driving in autonomous mode is an intervention: the operator's command
  // overrides the network while it keeps coming.
  auto drive = start_rcss(dir, *daemon, {"drive", "--mode", "autonomous", "--left", "-1", "--right", "1", "--for", "0.8"});
  auto t = wait_for(*monitor, [](const Telemetry& m) {
    return m.mode == "autonomous" && m.intervention && m.operator_cmd_rad_s && (*m.operator_cmd_rad_s)[0] == -1.0;
  }, 5s);
  EXPECT_TRUE(t.has_value());
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 0) << drive->err();
}

TEST_F(E2e, MonitorJsonPrintsCountTelemetryLines) {
  const auto r = rcss({"monitor", "--json", "--count", "5", "--rate", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::istringstream lines(r.out);
  std::string line;
  int n = 0;
  std::uint64_t last_tick = 0;
  while (std::getline(lines, line)) {
    const auto j = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << line;
    EXPECT_EQ(j.value("type", ""), "telemetry");
    EXPECT_EQ(j["sonar_m"].size(), 7u);
    EXPECT_TRUE(j.contains("truth"));
    const auto tick = j.value("tick", std::uint64_t{0});
    EXPECT_GT(tick, last_tick);
    last_tick = tick;
    ++n;
  }
  EXPECT_EQ(n, 5);
}

TEST_F(E2e, MonitorViewShowsTheFields) {
  const auto r = rcss({"monitor", "--count", "3", "--rate", "20"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* field : {"link up", "latency", "mode idle", "learning off", "units 0", "EMERGENCY STOP no",
                            "operator none", "commanded L", "measured L", "sonar [m]", "pose (odometry)", "pose (sim truth)"}) {
    EXPECT_NE(r.out.find(field), std::string::npos) << field << "\n" << r.out;
  }
  EXPECT_NE(r.out.find("  -90 deg"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  +90 deg"), std::string::npos) << r.out;
}

TEST_F(E2e, MonitorReconnectsAfterTheDaemonRestarts) {
  auto mon = start_rcss(dir, *daemon, {"monitor", "--json", "--count", "30", "--rate", "20"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry&) { return true; }, 2s));
  std::this_thread::sleep_for(400ms);  // some telemetry before the link drops
  const std::uint16_t port = daemon->port();
  monitor.reset();
  daemon.reset();  // SIGTERM: the link drops
  std::this_thread::sleep_for(300ms);
  ASSERT_TRUE(mon->running());  // not ended by the lost link
  Daemon again(dir, port, "obms2");
  ASSERT_TRUE(again.ok()) << again.log();
  ASSERT_TRUE(mon->wait(15s)) << mon->err();
  EXPECT_EQ(mon->exit_code(), 0) << mon->err();
  EXPECT_NE(mon->err().find("link down"), std::string::npos) << mon->err();
  EXPECT_EQ(line_count(mon->out()), 30u);
}

TEST_F(E2e, DriveEndsOnALostLinkAndDoesNotReconnect) {
  auto drive = start_rcss(dir, *daemon, {"drive", "--left", "1", "--right", "1", "--for", "30"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info && t.wheel_cmd_rad_s[0] > 0.5; }, 5s));
  monitor.reset();
  daemon->kill();  // no goodbye: the connection just breaks
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 7) << drive->err();
  EXPECT_EQ(line_count(drive->err()), 1u) << drive->err();
  EXPECT_NE(drive->err().find("does not reconnect"), std::string::npos) << drive->err();
}

TEST_F(E2e, DriveEndsWhenTheDaemonShutsDown) {
  auto drive = start_rcss(dir, *daemon, {"drive", "--left", "1", "--right", "1", "--for", "30"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info && t.wheel_cmd_rad_s[0] > 0.5; }, 5s));
  monitor.reset();
  daemon.reset();  // SIGTERM: obms zeroes the wheels, says shutdown, closes
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 7) << drive->err();
  EXPECT_EQ(line_count(drive->err()), 1u) << drive->err();
  EXPECT_NE(drive->err().find("shutting down"), std::string::npos) << drive->err();
}

// ---- recorded sessions (obms with a database) ----

struct E2eStore : E2e {
  void SetUp() override {
    daemon = std::make_unique<Daemon>(dir, 0, "obms-db", true);
    ASSERT_TRUE(daemon->ok()) << "obms did not start:\n" << daemon->log();
    monitor = watch(*daemon);
    ASSERT_NE(monitor, nullptr);
  }
};

TEST_F(E2eStore, SessionStartStopListAndRetrain) {
  auto r = rcss({"session", "start", "--note", "e2e demonstration"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // obms opened session 1 at start-up; this one ends it.
  EXPECT_EQ(r.out, "session 2 started (session 1 ended)\n");
  operator_gone();
  ASSERT_EQ(rcss({"learn", "on"}).exit_code, 0);
  operator_gone();
  r = rcss({"drive", "--left", "2", "--right", "2", "--for", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  r = rcss({"session", "stop"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "session 2 ended\n");
  operator_gone();
  r = rcss({"session", "stop"});  // none open now
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "no session");

  r = rcss({"session", "list", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto list = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(list.contains("sessions")) << r.out;
  ASSERT_EQ(list["sessions"].size(), 2u) << r.out;
  const auto& s2 = list["sessions"][1];
  EXPECT_EQ(s2.value("id", 0), 2);
  EXPECT_EQ(s2.value("note", ""), "e2e demonstration");
  EXPECT_GT(s2.value("learning_samples", 0), 5);
  EXPECT_TRUE(list["current"].is_null());
  r = rcss({"session", "list"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("e2e demonstration"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("teleop"), std::string::npos) << r.out;

  operator_gone();
  r = rcss({"retrain", "2", "--name", "again.json", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto trained = nlohmann::json::parse(r.out, nullptr, false);
  EXPECT_GT(trained.value("units", 0), 0) << r.out;
  EXPECT_TRUE(std::filesystem::exists(daemon->model_dir() + "/again.json"));
  operator_gone();
  r = rcss({"retrain", "99"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "99");
  r = rcss({"retrain", "2", "--set", "eps_min"});
  EXPECT_EQ(r.exit_code, 2);
  expect_one_error_line(r, "NAME=NUMBER");
}

// Issue 29: an episode from the command line (the lease is left between
// commands, the episode stays open), discarded; rcss session show lists it;
// after an estop, rcss sim place --reset puts the robot back and clears it.
TEST_F(E2eStore, EpisodeStartDriveDiscardSessionShowAndSimPlace) {
  auto r = rcss({"episode", "start", "demonstration", "--note", "e2e demo"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("(demonstration) started"), std::string::npos) << r.out;
  operator_gone();
  r = rcss({"drive", "--left", "2", "--right", "2", "--for", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  r = rcss({"episode", "end", "aborted", "--discard", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto ended = nlohmann::json::parse(r.out, nullptr, false);
  EXPECT_EQ(ended["episode"].value("discarded", false), true) << r.out;
  EXPECT_EQ(ended["episode"].value("units_end", -1), 0) << r.out;  // a fresh network: back to no units
  EXPECT_EQ(ended["counts"].value("discarded", 0), 1) << r.out;
  operator_gone();
  r = rcss({"episode", "end", "success"});  // none open now
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "no episode is open");

  r = rcss({"session", "show"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("demonstration"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("aborted*"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("e2e demo"), std::string::npos) << r.out;

  operator_gone();
  ASSERT_EQ(rcss({"estop"}).exit_code, 0);
  operator_gone();
  r = rcss({"sim", "place", "--x", "0.5", "--y", "0.5", "--reset"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("reset: mode idle"), std::string::npos) << r.out;
  EXPECT_EQ(status_json().value("mode", ""), "idle");
}

// Issue 15, bug 4: `rcss replay` sends replay right after welcome, here
// also right after the previous operator (rcss session stop) left. The
// replay must play the whole recorded session to every client and end
// "finished", never at once with "operator_lost" and nothing played.
TEST_F(E2eStore, ReplayRightAfterWelcomePlaysTheWholeSession) {
  auto r = rcss({"session", "start", "--note", "to replay"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  r = rcss({"drive", "--left", "2", "--right", "2", "--for", "0.6"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  operator_gone();
  r = rcss({"session", "list", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = rcss({"session", "stop"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // No operator_gone() here: the replay's hello follows the last client's exit.
  auto replay = start_rcss(dir, *daemon, {"replay", "2", "--rate", "4"});
  // Every client sees the recorded session as live telemetry.
  monitor->clear_telemetry();
  auto shown = wait_for(*monitor, [](const Telemetry& t) { return t.mode == "replay" && t.replay && t.replay->played > 0; }, 10s);
  ASSERT_TRUE(shown) << "no replayed telemetry; obms log:\n" << daemon->log();
  EXPECT_EQ(shown->replay->session, 2u);
  const std::uint64_t samples = shown->replay->samples;
  EXPECT_GT(samples, 5u);
  ASSERT_TRUE(replay->wait(30s)) << replay->err();
  EXPECT_EQ(replay->exit_code(), 0) << replay->out() << replay->err();
  EXPECT_EQ(replay->out(), "replay of session 2 ended: finished, " + std::to_string(samples) + " samples played\n")
      << replay->err();

  // Again, back to back: each replay connects right after the last one left.
  for (int attempt = 0; attempt < 3; ++attempt) {
    SCOPED_TRACE("attempt " + std::to_string(attempt));
    r = rcss({"replay", "2", "--rate", "4"}, 30s);
    EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
    EXPECT_EQ(r.out, "replay of session 2 ended: finished, " + std::to_string(samples) + " samples played\n") << r.err;
  }
}

TEST_F(E2e, SessionRequestsWithoutADatabaseAreRefused) {
  const auto r = rcss({"session", "list"});
  EXPECT_EQ(r.exit_code, 6);
  expect_one_error_line(r, "");
}

// ---- joystick through a FIFO ----

void put(int fd, std::uint8_t type, std::uint8_t number, std::int16_t value) {
  js_event e{};
  e.type = type;
  e.number = number;
  e.value = value;
  ASSERT_EQ(::write(fd, &e, sizeof e), static_cast<ssize_t>(sizeof e));
}

TEST_F(E2e, JoystickSessionThroughAFifoWithDeadmanReleaseAndDeviceLoss) {
  const std::string fifo = dir.file("js0");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto drive = start_rcss(dir, *daemon, {"drive", "--joystick", fifo});
  // Opening the write end waits for rcss to open the read end.
  const int js = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(js, 0);
  // The driver's initial state: centred, deadman (button 4) not pressed.
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 0, 0);
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 1, 0);
  put(js, JS_EVENT_BUTTON | JS_EVENT_INIT, 4, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));

  // Stick forward without the deadman: the wheels stay at zero.
  put(js, JS_EVENT_AXIS, 1, -32767);
  const auto idle_until = std::chrono::steady_clock::now() + 600ms;
  while (std::chrono::steady_clock::now() < idle_until) {
    if (auto t = monitor->next_telemetry(100ms)) {
      ASSERT_EQ(t->wheel_cmd_rad_s[0], 0.0);
      ASSERT_EQ(t->wheel_cmd_rad_s[1], 0.0);
    }
  }
  // Deadman pressed while pushed: still nothing until the stick is centred.
  put(js, JS_EVENT_BUTTON, 4, 1);
  std::this_thread::sleep_for(300ms);
  monitor->clear_telemetry();
  auto t = monitor->next_telemetry(1s);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->wheel_cmd_rad_s[0], 0.0);
  // Centre, then push: it drives (full stick = 0.5 m/s = 6.25 rad/s, the
  // daemon's limits apply).
  put(js, JS_EVENT_AXIS, 1, 0);
  std::this_thread::sleep_for(100ms);
  put(js, JS_EVENT_AXIS, 1, -32767);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 3.0 && m.wheel_cmd_rad_s[1] > 3.0; }, 3s));

  // Deadman released, stick still pushed: the operator command goes to zero.
  put(js, JS_EVENT_BUTTON, 4, 0);
  auto zero = wait_for(*monitor, [](const Telemetry& m) {
    return m.operator_cmd_rad_s && (*m.operator_cmd_rad_s)[0] == 0.0 && (*m.operator_cmd_rad_s)[1] == 0.0;
  }, 2s);
  ASSERT_TRUE(zero);
  EXPECT_FALSE(zero->deadman);  // zero by command, not by the daemon's timeout
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] == 0.0; }, 2s));

  // Press again from neutral and drive, then lose the device.
  put(js, JS_EVENT_AXIS, 1, 0);
  put(js, JS_EVENT_BUTTON, 4, 1);
  std::this_thread::sleep_for(100ms);
  put(js, JS_EVENT_AXIS, 1, -20000);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 1.0; }, 3s));
  ::close(js);  // unplugged: EOF
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 8);
  EXPECT_NE(drive->err().find("joystick " + fifo + " lost: end of file; stop sent"), std::string::npos) << drive->err();
  EXPECT_EQ(line_count(drive->err()), 1u) << drive->err();
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] == 0.0 && !m.operator_info; }, 3s));
}

TEST_F(E2e, JoystickSignalSendsStopAndReRaises) {
  const std::string fifo = dir.file("js1");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto drive = start_rcss(dir, *daemon, {"drive", "--joystick", fifo});
  const int js = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(js, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop"; }, 5s));
  put(js, JS_EVENT_BUTTON, 4, 1);
  std::this_thread::sleep_for(100ms);
  put(js, JS_EVENT_AXIS, 1, -32767);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 1.0; }, 3s));
  drive->signal(SIGINT);
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->term_signal(), SIGINT);
  ::close(js);
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] == 0.0; }, 3s));
}

// ---- evdev joystick through a FIFO named like /dev/input/eventN (issue 15) ----

void put_input(int fd, std::uint16_t type, std::uint16_t code, std::int32_t value) {
  input_event e{};
  e.type = type;
  e.code = code;
  e.value = value;
  ASSERT_EQ(::write(fd, &e, sizeof e), static_cast<ssize_t>(sizeof e));
}
void put_frame(int fd, std::uint16_t type, std::uint16_t code, std::int32_t value) {
  put_input(fd, type, code, value);
  put_input(fd, EV_SYN, SYN_REPORT, 0);
}

// rcss picks evdev by the name, reads frames with the default binding
// (ABS_Y forward, BTN_TL deadman, range -32768..32767 for a FIFO), keeps the
// deadman rules and stops the robot on garbage with one clear line.
TEST_F(E2e, EvdevJoystickThroughAFifoDrivesWithTheDeadmanAndStopsOnGarbage) {
  const std::string fifo = dir.file("event5");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  auto drive = start_rcss(dir, *daemon, {"drive", "--joystick", fifo});
  const int ev = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(ev, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));

  // Pushed without the deadman: nothing.
  put_frame(ev, EV_ABS, ABS_Y, -32767);
  const auto idle_until = std::chrono::steady_clock::now() + 400ms;
  while (std::chrono::steady_clock::now() < idle_until) {
    if (auto t = monitor->next_telemetry(100ms)) {
      ASSERT_EQ(t->wheel_cmd_rad_s[0], 0.0);
    }
  }
  // Centre, press, push: it drives.
  put_frame(ev, EV_ABS, ABS_Y, 0);
  put_frame(ev, EV_KEY, BTN_TL, 1);
  std::this_thread::sleep_for(100ms);
  put_input(ev, EV_MSC, MSC_SCAN, 0x90005);  // ignored
  put_frame(ev, EV_ABS, ABS_Y, -32767);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 3.0; }, 3s));
  // Released: zero by command.
  put_frame(ev, EV_KEY, BTN_TL, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) {
    return m.operator_cmd_rad_s && (*m.operator_cmd_rad_s)[0] == 0.0;
  }, 2s));
  // Fresh press from neutral, drive, then garbage.
  put_frame(ev, EV_ABS, ABS_Y, 0);
  put_frame(ev, EV_KEY, BTN_TL, 1);
  std::this_thread::sleep_for(100ms);
  put_frame(ev, EV_ABS, ABS_Y, -20000);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 1.0; }, 3s));
  put_input(ev, 0x1d, 0, 0);
  ASSERT_TRUE(drive->wait(5s));
  ::close(ev);
  EXPECT_EQ(drive->exit_code(), 8);
  EXPECT_NE(drive->err().find("evdev joystick " + fifo + " lost: garbage record"), std::string::npos) << drive->err();
  EXPECT_NE(drive->err().find("stop sent"), std::string::npos) << drive->err();
  EXPECT_EQ(line_count(drive->err()), 1u) << drive->err();
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] == 0.0 && !m.operator_info; }, 3s));
}

// ---- keyboard on a real pseudo-terminal ----

struct Pty {
  int master = -1;
  int slave = -1;
  ~Pty() {
    if (master >= 0) ::close(master);
    if (slave >= 0) ::close(slave);
  }
};

void open_pty(Pty& p) {
  p.master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(p.master, 0);
  ASSERT_EQ(::grantpt(p.master), 0);
  ASSERT_EQ(::unlockpt(p.master), 0);
  p.slave = ::open(::ptsname(p.master), O_RDWR | O_NOCTTY);
  ASSERT_GE(p.slave, 0);
}

bool cooked(int fd) {
  termios t{};
  return ::tcgetattr(fd, &t) == 0 && (t.c_lflag & (ICANON | ECHO)) == (ICANON | ECHO);
}

TEST_F(E2e, KeyboardDriveOnAPtyThenQuit) {
  Pty pty;
  open_pty(pty);
  auto drive = start_rcss(dir, *daemon, {"drive"}, pty.slave);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));
  // Raw mode: the keys arrive without Enter. Up arrow twice, W once: 0.3 of
  // 0.5 m/s = 0.15 m/s = 1.875 rad/s per wheel.
  ASSERT_EQ(::write(pty.master, "\x1b[A\x1b[Aw", 7), 7);
  auto t = wait_for(*monitor, [](const Telemetry& m) {
    return m.operator_cmd_rad_s && std::abs((*m.operator_cmd_rad_s)[0] - 1.875) < 1e-9;
  }, 3s);
  ASSERT_TRUE(t);
  EXPECT_NEAR((*t->operator_cmd_rad_s)[1], 1.875, 1e-9);
  ASSERT_EQ(::write(pty.master, " ", 1), 1);  // space: stop
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) {
    return m.operator_cmd_rad_s && (*m.operator_cmd_rad_s)[0] == 0.0;
  }, 3s));
  ASSERT_EQ(::write(pty.master, "q", 1), 1);
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->exit_code(), 0) << drive->err();
  EXPECT_TRUE(cooked(pty.slave));
}

TEST_F(E2e, KeyboardDriveRestoresTheTerminalOnSigterm) {
  Pty pty;
  open_pty(pty);
  auto drive = start_rcss(dir, *daemon, {"drive"}, pty.slave);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));
  EXPECT_FALSE(cooked(pty.slave));
  ASSERT_EQ(::write(pty.master, "w", 1), 1);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] > 0.0; }, 3s));
  drive->signal(SIGTERM);
  ASSERT_TRUE(drive->wait(5s));
  EXPECT_EQ(drive->term_signal(), SIGTERM);
  EXPECT_TRUE(cooked(pty.slave));
  EXPECT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.wheel_cmd_rad_s[0] == 0.0; }, 3s));
}


// ---- rcss teach: the whole procedure in one terminal (issue 29) ----

// One teach session through a real pty with scripted keys against obms on
// the simulator: three demonstrations (the first discarded, which returns
// the fresh network to no units, then re-recorded), five trials from the
// world's starts with one takeover (a drive key during the trial: a
// correction), then the episodes in the store and obms-store report's
// counts against the counts rcss teach printed. Every wait is for a state
// in telemetry, never for a time.
struct E2eTeach : E2e {
  void SetUp() override {
    // The teach preset keeps samples, so 'c' (model_consolidate) has some.
    daemon = std::make_unique<Daemon>(dir, 0, "obms-db", true, "[learning.ran]\npreset = \"teach\"\n");
    ASSERT_TRUE(daemon->ok()) << "obms did not start:\n" << daemon->log();
    monitor = watch(*daemon);
    ASSERT_NE(monitor, nullptr);
  }
};

TEST_F(E2eTeach, SessionOnAPtyMatchesTheStoreAndTheReport) {
  Pty pty;
  open_pty(pty);
  auto teach = start_rcss(dir, *daemon,
                          {"teach", "--world", std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json"}, pty.slave);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info.has_value(); }, 5s)) << teach->err();
  EXPECT_FALSE(cooked(pty.slave));
  const auto press = [&](const std::string& keys) {
    ASSERT_EQ(::write(pty.master, keys.data(), keys.size()), static_cast<ssize_t>(keys.size()));
  };
  const auto in_episode = [&](const std::string& kind) {
    return wait_for(*monitor, [&](const Telemetry& t) { return t.episode && t.episode->kind == kind; }, 5s);
  };
  // Ended: idle, or the stop a bump latched (the next p lifts it free).
  const auto no_episode = [&] {
    return wait_for(*monitor, [](const Telemetry& t) { return !t.episode && (t.mode == "idle" || t.mode == "estop"); }, 5s);
  };
  // `ticks` control ticks after `from` (the loop's own count, not a time).
  const auto ticks_after = [&](const Telemetry& from, std::uint64_t ticks) {
    const std::uint64_t until = from.tick + ticks;
    return wait_for(*monitor, [&](const Telemetry& t) { return t.tick >= until; }, 10s).has_value();
  };
  const auto demonstration = [&](const std::string& end_key) {
    press("p");  // the next start
    press("1");
    auto t = in_episode("demonstration");
    ASSERT_TRUE(t) << teach->out();
    EXPECT_EQ(t->mode, "teleop");
    EXPECT_TRUE(t->learning);
    press("ww");  // 0.2 of full speed ahead, up the corridor
    ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.units > 0 && m.wheel_cmd_rad_s[0] > 0.0; }, 5s))
        << teach->out();
    ASSERT_TRUE(ticks_after(*t, 20));
    press(" ");
    press(end_key);
    ASSERT_TRUE(no_episode()) << teach->out();
  };

  // The first demonstration goes wrong: discarded, the network is back to
  // what it was at its start (fresh: no units).
  demonstration("x");
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.units == 0 && !m.episode; }, 3s)) << teach->out();
  demonstration("y");
  demonstration("y");
  // Consolidate the two kept demonstrations and save the network (both
  // need idle; the keys are handled in order, before the first trial).
  press("c");
  press("m");

  // Five trials; the third is taken over with a drive key.
  for (int i = 0; i < 5; ++i) {
    press("p");
    press("2");
    auto t = in_episode("trial");
    ASSERT_TRUE(t) << teach->out();
    EXPECT_EQ(t->mode, "autonomous");
    EXPECT_FALSE(t->learning);
    ASSERT_TRUE(ticks_after(*t, 10));
    if (i == 2) {
      press("w");
      auto c = in_episode("correction");
      ASSERT_TRUE(c) << teach->out();
      EXPECT_TRUE(c->learning);
      EXPECT_EQ(c->episode->parent, t->episode->id);
      ASSERT_TRUE(ticks_after(*c, 10));
      press(" ");
    }
    press(i == 4 ? "n" : "y");
    ASSERT_TRUE(no_episode()) << teach->out();
  }
  press("q");
  ASSERT_TRUE(teach->wait(10s)) << teach->out();
  ASSERT_EQ(teach->exit_code(), 0) << teach->err();
  EXPECT_TRUE(cooked(pty.slave));
  EXPECT_NE(teach->out().find("consolidated"), std::string::npos) << teach->out();
  EXPECT_TRUE(std::filesystem::exists(daemon->model_dir() + "/model.json"));

  // The counts rcss teach printed last.
  const std::string out = teach->out();
  const std::regex last(R"(rcss teach ended: demos (\d+) \(discarded (\d+)\)  trials (\d+)  successes (\d+)  )"
                        R"(takeovers (\d+)  corrections (\d+)  resets (\d+)  units (\d+))");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(out, m, last)) << out;
  const auto n = [&](int i) { return std::stoi(m[i].str()); };
  EXPECT_EQ(n(1), 2);  // demonstrations kept
  EXPECT_EQ(n(2), 1);  // discarded
  EXPECT_EQ(n(3), 5);  // trials, the one taken over included
  EXPECT_EQ(n(4), 3);  // successes: the taken-over trial and the last failed
  EXPECT_EQ(n(5), 1);  // takeovers
  EXPECT_EQ(n(6), 1);  // corrections

  // The episodes in the store, in order.
  operator_gone();
  auto shown = rcss({"session", "show", "--json"});
  ASSERT_EQ(shown.exit_code, 0) << shown.err;
  const auto list = nlohmann::json::parse(shown.out, nullptr, false);
  ASSERT_TRUE(list.contains("episodes")) << shown.out;
  const auto& eps = list["episodes"];
  const std::vector<std::string> kinds{"demonstration", "demonstration", "demonstration", "trial",
                                       "trial",         "trial",         "correction",    "trial", "trial"};
  ASSERT_EQ(eps.size(), kinds.size()) << shown.out;
  for (std::size_t i = 0; i < kinds.size(); ++i) {
    EXPECT_EQ(eps[i].value("kind", ""), kinds[i]) << i;
    EXPECT_EQ(eps[i].value("discarded", true), i == 0) << i;
  }
  EXPECT_EQ(eps[0].value("outcome", ""), "aborted");
  EXPECT_EQ(eps[5].value("outcome", ""), "failure");
  EXPECT_EQ(eps[5].value("reason", ""), "takeover");
  EXPECT_EQ(eps[6].value("parent", 0), eps[5].value("id", -1));
  EXPECT_EQ(eps[8].value("outcome", ""), "failure");

  // obms-store report of the session gives the same counts.
  const std::uint64_t session = list.value("session", 0);
  daemon->stop();
  Spawn s;
  s.argv = {std::string(OBMS_BINARY_DIR) + "/bin/obms-store", "report", std::to_string(session), "--db",
            dir.file("obms-db.db"), "--json"};
  s.dir = dir.dir().string();
  s.tag = "report";
  auto report = spawn(s);
  ASSERT_TRUE(report->wait(30s));
  ASSERT_EQ(report->exit_code(), 0) << report->err();
  const auto r = nlohmann::json::parse(report->out(), nullptr, false);
  ASSERT_TRUE(r.is_object()) << report->out();
  EXPECT_EQ(r.value("demos", -1), n(1)) << report->out();
  EXPECT_EQ(r.value("discarded", -1), n(2));
  EXPECT_EQ(r.value("trials_total", -1), n(3));
  EXPECT_EQ(r.value("successes", -1), n(4));
  EXPECT_EQ(r.value("takeovers", -1), n(5));
  EXPECT_EQ(r.value("corrections", -1), n(6));
  EXPECT_EQ(r.value("units", -1), n(8));
}


// Issue 29: anyone watching can stop the robot. `rcss monitor` on a
// terminal reads keys: `e` sends estop as a monitor while someone else
// holds the lease and drives; `q` quits with the terminal restored.
TEST_F(E2e, MonitorEstopKeyStopsTheRobotWhileSomeoneElseDrives) {
  auto hold = start_rcss(dir, *daemon, {"mode", "teleop", "--hold", "30"});
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.mode == "teleop" && t.operator_info; }, 5s));
  Pty pty;
  open_pty(pty);
  auto view = start_rcss(dir, *daemon, {"monitor"}, pty.slave);
  ASSERT_TRUE(obms_test::eventually([&] { return view->out().find("keys: e emergency stop") != std::string::npos; }, 5s))
      << view->out() << view->err();
  EXPECT_FALSE(cooked(pty.slave));
  ASSERT_EQ(::write(pty.master, "e", 1), 1);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.estop && t.mode == "estop"; }, 5s));
  ASSERT_TRUE(obms_test::eventually([&] { return view->out().find("estop sent: mode estop") != std::string::npos; }, 5s))
      << view->out();
  ASSERT_EQ(::write(pty.master, "q", 1), 1);
  ASSERT_TRUE(view->wait(5s));
  EXPECT_EQ(view->exit_code(), 0) << view->err();
  EXPECT_TRUE(cooked(pty.slave));
  ASSERT_TRUE(hold->wait(5s));
  EXPECT_EQ(hold->exit_code(), 9) << hold->err();  // the holder sees its mode stopped
}


// rcss teach with a joystick (js_event records through a FIFO): Y starts a
// demonstration driven with the deadman and stick, A ends it a success;
// the right shoulder starts a trial, the deadman and a push take it over
// (a correction), B ends that; an unplugged joystick ends teach (exit 8)
// with the stop sent and the terminal restored.
// Issue 29: the buttons are the operator's to assign (--buttons over the
// config's), and 'place' works without --world: obms tells the world's
// starts in welcome.world_starts.
TEST_F(E2eTeach, ReassignedButtonsAndPlaceWithoutTheWorldFile) {
  const std::string fifo = dir.file("js0");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Pty pty;
  open_pty(pty);
  auto teach = start_rcss(dir, *daemon, {"teach", "--joystick", fifo, "--buttons", "demonstration=2,discard=3,place=6,reset=none"},
                          pty.slave);
  const int js = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(js, 0);
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 0, 0);
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 1, 0);
  for (std::uint8_t b = 0; b < 8; ++b) put(js, JS_EVENT_BUTTON | JS_EVENT_INIT, b, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info.has_value(); }, 5s)) << teach->err();
  const auto press = [&](std::uint8_t button) {
    put(js, JS_EVENT_BUTTON, button, 1);
    put(js, JS_EVENT_BUTTON, button, 0);
  };
  // Place twice: start 1 is where the robot began, start 2 is the
  // corridor's [0.55, 0.8, 90].
  press(6);
  press(6);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) {
    return t.truth && std::abs(t.truth->x_m - 0.55) < 0.01 && std::abs(t.truth->y_m - 0.8) < 0.01;
  }, 5s)) << teach->out();
  press(2);  // X, now demonstration (it was discard)
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.episode && t.episode->kind == "demonstration"; }, 5s))
      << teach->out();
  press(3);  // Y, now discard
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return !t.episode && t.mode == "idle"; }, 5s)) << teach->out();
  ::close(js);
  ASSERT_TRUE(teach->wait(5s));
  EXPECT_NE(teach->out().find("placed at start 2"), std::string::npos) << teach->out();
  EXPECT_NE(teach->out().find("rcss teach ended: demos 0 (discarded 1)"), std::string::npos) << teach->out();

  // A bad mapping is refused before anything moves, naming the entry.
  auto bad = start_rcss(dir, *daemon, {"teach", "--joystick", fifo, "--buttons", "trial=4"}, pty.slave);
  ASSERT_TRUE(bad->wait(5s));
  EXPECT_NE(bad->exit_code(), 0);
  EXPECT_NE(bad->err().find("is the deadman"), std::string::npos) << bad->err();
}

TEST_F(E2eTeach, JoystickButtonsAndStickThroughAFifo) {
  const std::string fifo = dir.file("js0");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  Pty pty;
  open_pty(pty);
  auto teach = start_rcss(dir, *daemon, {"teach", "--joystick", fifo}, pty.slave);
  const int js = ::open(fifo.c_str(), O_WRONLY);  // waits for rcss to open the read end
  ASSERT_GE(js, 0);
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 0, 0);
  put(js, JS_EVENT_AXIS | JS_EVENT_INIT, 1, 0);
  for (std::uint8_t b = 0; b < 8; ++b) put(js, JS_EVENT_BUTTON | JS_EVENT_INIT, b, 0);
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return t.operator_info.has_value(); }, 5s)) << teach->err();
  const auto in_episode = [&](const std::string& kind) {
    return wait_for(*monitor, [&](const Telemetry& t) { return t.episode && t.episode->kind == kind; }, 5s);
  };
  const auto press = [&](std::uint8_t button) {
    put(js, JS_EVENT_BUTTON, button, 1);
    put(js, JS_EVENT_BUTTON, button, 0);
  };
  // Hold the deadman from neutral, then push: a fresh press drives.
  const auto drive_forward = [&] {
    put(js, JS_EVENT_BUTTON, 4, 1);
    put(js, JS_EVENT_AXIS, 1, -16000);
  };
  const auto let_go = [&] {
    put(js, JS_EVENT_AXIS, 1, 0);
    put(js, JS_EVENT_BUTTON, 4, 0);
  };

  press(3);  // Y: demonstration
  ASSERT_TRUE(in_episode("demonstration")) << teach->out();
  drive_forward();
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& m) { return m.units > 0 && m.wheel_cmd_rad_s[0] > 1.0; }, 5s))
      << teach->out();
  let_go();
  press(0);  // A: success
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return !t.episode && t.mode == "idle"; }, 5s)) << teach->out();

  press(5);  // right shoulder: trial
  auto trial = in_episode("trial");
  ASSERT_TRUE(trial) << teach->out();
  drive_forward();  // the takeover
  auto correction = in_episode("correction");
  ASSERT_TRUE(correction) << teach->out();
  EXPECT_EQ(correction->episode->parent, trial->episode->id);
  let_go();
  press(1);  // B: failure
  ASSERT_TRUE(wait_for(*monitor, [](const Telemetry& t) { return !t.episode && t.mode == "idle"; }, 5s)) << teach->out();

  ::close(js);  // unplugged
  ASSERT_TRUE(teach->wait(5s));
  EXPECT_EQ(teach->exit_code(), 8) << teach->err();
  EXPECT_NE(teach->err().find("lost: end of file; stop sent"), std::string::npos) << teach->err();
  EXPECT_TRUE(cooked(pty.slave));
  EXPECT_NE(teach->out().find("rcss teach ended: demos 1 (discarded 0)  trials 1  successes 0  takeovers 1  "
                              "corrections 1"),
            std::string::npos)
      << teach->out();
}

}  // namespace
