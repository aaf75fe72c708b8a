// End to end: the serial backend (make_board_robot, serial MCM + SCM)
// against the real board-emu process over real ptys on the simulated
// corridor, driven through the hal::Robot interface, with each fault the
// emulator injects. Real time by necessity (a child process and ptys): each
// test runs a couple of seconds and asserts with generous tolerances.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <sstream>
#include <thread>

#include <toml++/toml.h>

#include "hal/boards/board_robot.hpp"
#include "hal/serial/mcm.hpp"
#include "tests/support/eventually.hpp"

extern char** environ;

using namespace std::chrono_literals;

namespace {

/// board-emu as a child process; its stdout lines are collected.
class EmulatorProcess {
 public:
  explicit EmulatorProcess(std::vector<std::string> extra_args) {
    static std::atomic<int> counter{0};
    link_ = "/tmp/obms-e2e-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
    std::vector<std::string> args{std::string(OBMS_BINARY_DIR) + "/bin/board-emu", "--link", link_, "--noise-scale", "0",
                                  "--duration", "30"};
    args.insert(args.end(), extra_args.begin(), extra_args.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    int pipefd[2];
    if (::pipe2(pipefd, O_CLOEXEC) != 0) return;
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDOUT_FILENO);
    if (::posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
    ::close(pipefd[1]);
    out_fd_ = pipefd[0];
    spawned_ = std::chrono::steady_clock::now();
    reader_ = std::thread([this] { read_lines(); });
  }
  ~EmulatorProcess() { stop(); }

  /// Sends SIGTERM and waits; the output is complete afterwards.
  void stop() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      int status = 0;
      ::waitpid(pid_, &status, 0);
      pid_ = -1;
    }
    if (reader_.joinable()) reader_.join();
    if (out_fd_ >= 0) ::close(out_fd_);
    out_fd_ = -1;
  }
  bool wait_ready(std::chrono::milliseconds limit = 5000ms) {
    return obms_test::eventually([this] { return !find("ready").empty(); }, limit);
  }
  /// First line starting with `prefix`, or "".
  std::string find(const std::string& prefix) {
    std::lock_guard lock(mutex_);
    for (const auto& l : lines_) {
      if (l.rfind(prefix, 0) == 0) return l;
    }
    return {};
  }
  /// t= of the first "event <what>" line, or NaN.
  double event_time(const std::string& what) {
    const std::string l = find("event " + what + " ");
    const auto p = l.find("t=");
    return p == std::string::npos ? std::nan("") : std::stod(l.substr(p + 2));
  }
  /// A "key=value" number from the final stats line, or NaN.
  double stat(const std::string& key) {
    const std::string l = find("stats ");
    const auto p = l.find(key + "=");
    return p == std::string::npos ? std::nan("") : std::stod(l.substr(p + key.size() + 1));
  }
  [[nodiscard]] const std::string& link() const { return link_; }
  /// Seconds since the child was spawned (its own clock starts a little later).
  [[nodiscard]] double since_spawn() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - spawned_).count();
  }

 private:
  void read_lines() {
    std::string partial;
    char buf[512];
    for (;;) {
      const ssize_t n = ::read(out_fd_, buf, sizeof buf);
      if (n <= 0) break;
      partial.append(buf, static_cast<std::size_t>(n));
      std::size_t nl = 0;
      while ((nl = partial.find('\n')) != std::string::npos) {
        std::lock_guard lock(mutex_);
        lines_.push_back(partial.substr(0, nl));
        partial.erase(0, nl + 1);
      }
    }
  }

  std::string link_;
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::chrono::steady_clock::time_point spawned_;
  std::thread reader_;
  std::mutex mutex_;
  std::vector<std::string> lines_;
};

std::unique_ptr<hal::Robot> make_robot(const EmulatorProcess& emu) {
  std::ostringstream cfg;
  cfg << "[boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"" << emu.link() << ".mcm\"\nsilence_timeout_ms = 250\n"
      << "[boards.scm]\nkind = \"serial_scm\"\ndevice = \"" << emu.link() << ".scm\"\nsilence_timeout_ms = 250\n";
  auto r = hal::make_board_robot(toml::parse(cfg.str()), hal::RobotDescription{});
  return r ? std::move(r.value()) : nullptr;
}

hal::serial::SerialMcm* mcm_of(hal::Robot& robot) {
  auto* b = dynamic_cast<hal::boards::BoardRobot*>(&robot);
  return b == nullptr ? nullptr : dynamic_cast<hal::serial::SerialMcm*>(b->parts().front().get());
}

/// One 50 Hz control tick as obms does it: read; on a fault command zero.
struct Tick {
  hal::Status status;
  hal::SensorFrame frame;
};
Tick tick(hal::Robot& robot, const hal::WheelCommand& want) {
  Tick t;
  t.status = robot.read(common::Duration{0}, t.frame);
  (void)robot.write(t.status == hal::Status::ok ? want : hal::WheelCommand{});
  std::this_thread::sleep_for(20ms);
  return t;
}

}  // namespace

TEST(SerialE2E, RobotMovesWhenCommandedAndSensorValuesArrive) {
  EmulatorProcess emu({});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  auto c = robot->configure();
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(robot->activate());
  Tick last{};
  int ok = 0;
  for (int i = 0; i < 50; ++i) {
    last = tick(*robot, hal::WheelCommand{2.0, 2.0});
    ok += last.status == hal::Status::ok ? 1 : 0;
  }
  EXPECT_GE(ok, 48);
  // ~1 s at up to 2 rad/s: over 1 rad of wheel turn = 326 ticks.
  EXPECT_GT(last.frame.encoder_ticks[0], 300);
  EXPECT_GT(last.frame.encoder_ticks[1], 300);
  EXPECT_NEAR(last.frame.wheel_speed_rad_s[0], 2.0, 0.3);
  // Corridor start (0.8, 0.6) facing +y between walls at x = 0 and x = 1.6:
  // the side sonars see 0.8 - 0.25 = 0.55 m, the compass 90 degrees.
  ASSERT_EQ(last.frame.sonar_count, 7U);
  EXPECT_NEAR(last.frame.sonar_range_m[0], 0.55, 0.05);
  EXPECT_NEAR(last.frame.sonar_range_m[6], 0.55, 0.05);
  EXPECT_NEAR(last.frame.compass_heading_deg, 90.0, 3.0);
  EXPECT_TRUE(last.frame.health.motor_board_ok);
  EXPECT_TRUE(last.frame.health.sensor_board_ok);
  EXPECT_EQ(last.frame.health.bad_frames, 0U);
  ASSERT_TRUE(robot->deactivate());
}

TEST(SerialE2E, BitErrorsAreDroppedAndCountedAndNeverReachTheWheels) {
  EmulatorProcess emu({"--bit-error-rate", "0.001", "--seed", "3"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  auto c = robot->configure();
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(robot->activate());
  Tick last{};
  for (int i = 0; i < 75; ++i) {
    last = tick(*robot, hal::WheelCommand{1.5, 1.5});
    for (std::size_t s = 0; s < last.frame.sonar_count; ++s) {
      ASSERT_GE(last.frame.sonar_range_m[s], 0.10);
      ASSERT_LE(last.frame.sonar_range_m[s], 3.00);
    }
    ASSERT_LE(std::fabs(last.frame.wheel_speed_rad_s[0]), 3.0);
  }
  EXPECT_GT(last.frame.health.bad_frames, 0U);  // the host dropped corrupted frames
  EXPECT_GT(last.frame.encoder_ticks[0], 300);   // and kept driving
  (void)robot->deactivate();
  robot.reset();
  emu.stop();
  // The MCM's decoder dropped corrupted setpoints: none was ever applied.
  EXPECT_GT(emu.stat("mcm_rx_bad_frames"), 0.0);
  EXPECT_GT(emu.stat("setpoints"), 50.0);
  EXPECT_LE(emu.stat("max_abs_setpoint_rad_s"), 1.5 + 1e-9);
  std::printf("bit errors: host bad_frames=%u, mcm_rx_bad_frames=%.0f, setpoints=%.0f, max_abs_setpoint=%.3f\n",
              last.frame.health.bad_frames, emu.stat("mcm_rx_bad_frames"), emu.stat("setpoints"),
              emu.stat("max_abs_setpoint_rad_s"));
}

TEST(SerialE2E, SilentBoardStopsTheRobotWithinOneWatchdogPeriodAndTheLinkRecovers) {
  EmulatorProcess emu({"--silence-after", "0.8", "--silence-for", "0.8"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  ASSERT_TRUE(robot->configure());
  ASSERT_TRUE(robot->activate());
  double first_error_s = -1.0;
  double recovered_s = -1.0;
  std::int64_t ticks_at_recovery = 0;
  Tick last{};
  while (emu.since_spawn() < 2.6) {
    last = tick(*robot, hal::WheelCommand{2.0, 2.0});
    if (last.status != hal::Status::ok && first_error_s < 0.0) first_error_s = emu.since_spawn();
    if (first_error_s > 0.0 && recovered_s < 0.0 && last.status == hal::Status::ok) {
      recovered_s = emu.since_spawn();
      ticks_at_recovery = last.frame.encoder_ticks[0];
    }
  }
  ASSERT_GT(first_error_s, 0.0) << "the backend never reported the silent board";
  ASSERT_GT(recovered_s, 0.0) << "the link never recovered";
  EXPECT_GE(last.frame.health.timeouts, 1U);
  EXPECT_GT(last.frame.encoder_ticks[0], ticks_at_recovery + 50);  // moving again when commanded
  (void)robot->deactivate();
  robot.reset();
  emu.stop();
  const double silence = emu.event_time("silence_start");
  const double watchdog = emu.event_time("watchdog_stop");
  ASSERT_FALSE(std::isnan(silence));
  ASSERT_FALSE(std::isnan(watchdog));
  // The MCM stops its motors 200 ms after the last setpoint reached it.
  EXPECT_GE(watchdog - silence, 0.15);
  EXPECT_LE(watchdog - silence, 0.30);
  // The host saw the fault (250 ms timeout) well within a second of the silence.
  EXPECT_LT(first_error_s - silence, 1.0);
  std::printf("silence at %.3f s: watchdog_stop +%.3f s, host fault at ~+%.3f s (spawn clock), recovered at %.3f s\n",
              silence, watchdog - silence, first_error_s - silence, recovered_s);
}

TEST(SerialE2E, UnpluggedLineIsAFaultAndReconnectsAtTheSameLinkPath) {
  EmulatorProcess emu({"--unplug-after", "0.6", "--unplug-for", "0.6"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  ASSERT_TRUE(robot->configure());
  ASSERT_TRUE(robot->activate());
  bool saw_error = false;
  bool recovered = false;
  std::int64_t prev_ticks = 0;
  bool monotonic = true;
  Tick last{};
  while (emu.since_spawn() < 2.6) {
    last = tick(*robot, hal::WheelCommand{1.5, 1.5});
    saw_error = saw_error || last.status != hal::Status::ok;
    recovered = recovered || (saw_error && last.status == hal::Status::ok);
    // The unplug deactivated the robot; the owner's reset re-activates it.
    if (last.status == hal::Status::ok && robot->state() == hal::State::inactive) {
      ASSERT_TRUE(robot->activate());
    }
    monotonic = monotonic && last.frame.encoder_ticks[0] >= prev_ticks;
    prev_ticks = last.frame.encoder_ticks[0];
  }
  EXPECT_TRUE(saw_error);
  EXPECT_TRUE(recovered);
  EXPECT_EQ(last.status, hal::Status::ok);
  EXPECT_TRUE(monotonic) << "ticks jumped back across the reconnect";
  auto* mcm = mcm_of(*robot);
  ASSERT_NE(mcm, nullptr);
  EXPECT_GE(mcm->link_stats().drops, 1U);
  EXPECT_GE(mcm->link_stats().reconnects, 1U);
  emu.stop();
  EXPECT_FALSE(std::isnan(emu.event_time("unplug")));
  EXPECT_FALSE(std::isnan(emu.event_time("replug")));
}

// The HAL contract on the serial backend: an unplugged line makes read()
// return Status::deactivate with the robot deactivated (power off: no drive
// when the line comes back on its own), and activate() - obms's reset -
// drives again once the board is back.
TEST(SerialE2E, UnpluggedLineDeactivatesTheRobotAndActivateDrivesAgain) {
  EmulatorProcess emu({"--unplug-after", "0.6", "--unplug-for", "0.6"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  ASSERT_TRUE(robot->configure());
  ASSERT_TRUE(robot->activate());
  bool saw_deactivate = false;
  while (emu.since_spawn() < 2.0 && !saw_deactivate) {
    saw_deactivate = tick(*robot, hal::WheelCommand{1.5, 1.5}).status == hal::Status::deactivate;
  }
  ASSERT_TRUE(saw_deactivate) << "the unplug was never reported as Status::deactivate";
  EXPECT_EQ(robot->state(), hal::State::inactive);
  EXPECT_EQ(robot->write(hal::WheelCommand{1.5, 1.5}), hal::Status::error) << "writes refused while inactive";

  // The line comes back: reads recover, but the robot stays inactive.
  Tick last{hal::Status::deactivate, {}};
  while (emu.since_spawn() < 3.0 && last.status != hal::Status::ok) last = tick(*robot, hal::WheelCommand{});
  ASSERT_EQ(last.status, hal::Status::ok) << "the line did not come back";
  EXPECT_EQ(robot->state(), hal::State::inactive);
  const std::int64_t parked = last.frame.encoder_ticks[0];
  for (int i = 0; i < 10; ++i) last = tick(*robot, hal::WheelCommand{1.5, 1.5});
  EXPECT_LE(std::llabs(last.frame.encoder_ticks[0] - parked), 2) << "the wheels turned without a reset";

  auto activated = robot->activate();
  ASSERT_TRUE(activated) << activated.error().message;
  EXPECT_EQ(robot->state(), hal::State::active);
  for (int i = 0; i < 25; ++i) last = tick(*robot, hal::WheelCommand{1.5, 1.5});
  EXPECT_EQ(last.status, hal::Status::ok);
  EXPECT_GT(last.frame.encoder_ticks[0], parked + 50) << "no motion after activate()";
}

TEST(SerialE2E, DelayedLineStillDrivesWithinTheTimeout) {
  EmulatorProcess emu({"--delay-ms", "60"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  auto c = robot->configure();
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(robot->activate());
  Tick last{};
  int ok = 0;
  for (int i = 0; i < 50; ++i) {
    last = tick(*robot, hal::WheelCommand{2.0, 2.0});
    ok += last.status == hal::Status::ok ? 1 : 0;
  }
  EXPECT_GE(ok, 45);
  EXPECT_GT(last.frame.encoder_ticks[0], 200);
  EXPECT_EQ(last.frame.health.timeouts, 0U);
}

TEST(SerialE2E, WrongProtocolVersionIsAClearErrorAtConfigure) {
  EmulatorProcess emu({"--mcm-protocol-version", "2"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  auto c = robot->configure();
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, "protocol_version");
  EXPECT_NE(c.error().message.find(emu.link() + ".mcm"), std::string::npos) << c.error().message;
  EXPECT_NE(c.error().message.find("version 2"), std::string::npos) << c.error().message;
}

// Issue 30: the SCM's POWER_STATUS frame carries the simulator's pack, which
// the motors' load discharges faster than the base load alone.
TEST(SerialE2E, PowerStatusCarriesTheBatteryTheMotorsDischarge) {
  EmulatorProcess emu({"--battery-charge", "0.5"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  auto c = robot->configure();
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE(robot->activate());
  double rest_a = 0.0;
  int rest_n = 0;
  for (int i = 0; i < 25; ++i) {
    auto t = tick(*robot, hal::WheelCommand{});
    if (i >= 10 && t.frame.battery.present) {
      rest_a += t.frame.battery.current_a;
      ++rest_n;
    }
  }
  ASSERT_GT(rest_n, 10);
  rest_a /= rest_n;
  // 40 W base load from a half-charged 8S LiFePO4 pack (26.4 V at rest): 1.5 A.
  EXPECT_NEAR(rest_a, 1.52, 0.1);
  double drive_a = 0.0;
  int drive_n = 0;
  Tick last{};
  for (int i = 0; i < 40; ++i) {
    last = tick(*robot, hal::WheelCommand{6.0, 6.0});
    if (last.frame.battery.present) {
      drive_a += last.frame.battery.current_a;
      ++drive_n;
    }
  }
  ASSERT_GT(drive_n, 30);
  drive_a /= drive_n;
  EXPECT_GT(drive_a, rest_a + 0.1);  // accelerating 40 kg to 0.48 m/s and rolling it
  const auto& b = last.frame.battery;
  ASSERT_TRUE(b.present);
  EXPECT_NEAR(b.voltage_v, 26.3, 0.3);
  EXPECT_LT(b.charge_fraction, 0.5);
  EXPECT_GT(b.charge_fraction, 0.49);
  ASSERT_TRUE(b.temperature_c);
  EXPECT_NEAR(*b.temperature_c, 25.0, 1.0);
  ASSERT_TRUE(robot->deactivate());
}

TEST(SerialE2E, ABoardWithoutABatteryMonitorReportsNoBattery) {
  EmulatorProcess emu({"--no-battery-monitor"});
  ASSERT_TRUE(emu.wait_ready());
  auto robot = make_robot(emu);
  ASSERT_TRUE(robot);
  ASSERT_TRUE(robot->configure());
  ASSERT_TRUE(robot->activate());
  Tick last{};
  for (int i = 0; i < 20; ++i) last = tick(*robot, hal::WheelCommand{});
  EXPECT_EQ(last.status, hal::Status::ok);
  EXPECT_FALSE(last.frame.battery.present);
  ASSERT_TRUE(robot->deactivate());
}
