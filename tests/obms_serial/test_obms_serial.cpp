// obms --hal serial end to end: build/bin/board-emu runs the MCM and SCM
// firmware on the simulated world behind two ptys, build/bin/obms opens them
// through the real serial backend (hal/boards), and operators connect over
// real TCP with proto::Client. Then the emulator's fault injection (silence,
// unplug) must turn into a fault reported to every client with the wheels at
// zero, and a reset must bring the robot back once the line returns.
// Also: the [hal] start-up errors as a user sees them from the binary.
//
// Two processes in real time: the waits are generous and nothing asserts a
// duration, only the order of what happens.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "proto/client.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const std::string kBin = std::string(OBMS_BINARY_DIR) + "/bin/";
const std::string kWorld = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";

// A child process with stdout and stderr on one pipe; SIGTERM (then
// SIGKILL) and reaped on destruction.
class Child {
 public:
  static std::unique_ptr<Child> spawn(const std::vector<std::string>& args) {
    int fds[2];
    if (::pipe2(fds, O_CLOEXEC) != 0) return nullptr;
    const pid_t pid = ::fork();
    if (pid < 0) return nullptr;
    if (pid == 0) {
      ::dup2(fds[1], 1);
      ::dup2(fds[1], 2);
      std::vector<char*> argv;
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    return std::unique_ptr<Child>(new Child(pid, fds[0]));
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (!exited_) {
      ::kill(pid_, SIGTERM);
      if (!wait_exit(5s)) {
        ::kill(pid_, SIGKILL);
        int st = 0;
        ::waitpid(pid_, &st, 0);
      }
    }
    ::close(fd_);
  }

  /// Next output line, or nullopt when none arrives within timeout / EOF.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {
      const auto nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        all_ += line + "\n";
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
      if (left <= 0 || eof_) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      char buf[4096];
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) {
        eof_ = true;
        if (!buffer_.empty()) buffer_ += "\n";
        continue;
      }
      buffer_.append(buf, static_cast<std::size_t>(n));
    }
  }
  /// Reads lines until one contains `text` (the line), or nullopt.
  std::optional<std::string> wait_for(const std::string& text, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      auto line = read_line(std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
      if (!line) return std::nullopt;
      if (line->find(text) != std::string::npos) return line;
    }
    return std::nullopt;
  }
  /// Exit status once it exits within timeout (reading its output meanwhile).
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      int st = 0;
      const pid_t r = ::waitpid(pid_, &st, WNOHANG);
      if (r == pid_) {
        exited_ = true;
        while (read_line(50ms)) {
        }
        return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
      (void)read_line(50ms);
    }
    return std::nullopt;
  }
  /// Every line read so far.
  [[nodiscard]] const std::string& output() const { return all_; }

 private:
  Child(pid_t pid, int fd) : pid_(pid), fd_(fd) {}
  pid_t pid_;
  int fd_;
  bool exited_ = false;
  bool eof_ = false;
  std::string buffer_;
  std::string all_;
};

std::string write_file(const std::string& path, const std::string& text) {
  std::ofstream(path) << text;
  return path;
}

std::string boards_config(const obms_test::TempDir& dir, const std::string& backend, const std::string& mcm_device,
                          const std::string& scm_device) {
  return "[hal]\nbackend = \"" + backend + "\"\n" +
         "[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"" + mcm_device + "\"\n" +
         "[hal.boards.scm]\nkind = \"serial_scm\"\ndevice = \"" + scm_device + "\"\n" +
         "[model]\ndir = \"" + dir.file("models") + "\"\n";
}

std::unique_ptr<Child> start_emulator(const obms_test::TempDir& dir, std::vector<std::string> extra = {}) {
  std::vector<std::string> args{kBin + "board-emu", "--world", kWorld, "--link", dir.file("robot")};
  args.insert(args.end(), extra.begin(), extra.end());
  auto emu = Child::spawn(args);
  if (emu && !emu->wait_for("ready", 20s)) return nullptr;
  return emu;
}

std::unique_ptr<Child> start_obms(const std::string& config, std::vector<std::string> extra = {}) {
  std::vector<std::string> args{kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"};
  args.insert(args.end(), extra.begin(), extra.end());
  return Child::spawn(args);
}

// The port from "obms serving on 127.0.0.1:PORT (...)".
std::optional<std::uint16_t> serving_port(Child& obms) {
  auto line = obms.wait_for("serving on 127.0.0.1:", 30s);
  if (!line) return std::nullopt;
  const auto at = line->find("serving on 127.0.0.1:") + std::string("serving on 127.0.0.1:").size();
  return static_cast<std::uint16_t>(std::stoi(line->substr(at)));
}

std::unique_ptr<proto::Client> connect(std::uint16_t port, proto::Role role, const std::string& name) {
  proto::ClientOptions o;
  o.port = port;
  o.role = role;
  o.name = name;
  auto c = proto::Client::connect(o);
  if (!c) {
    ADD_FAILURE() << name << ": " << c.error().message;
    return nullptr;
  }
  return std::move(*c);
}

// Waits for telemetry satisfying pred, up to timeout.
template <class Pred>
std::optional<proto::Telemetry> telemetry_until(proto::Client& c, Pred pred, std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    auto t = c.next_telemetry(200ms);
    if (t && pred(*t)) return t;
  }
  return std::nullopt;
}

double angle_diff_deg(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d < -180.0) d += 360.0;
  return d;
}

// Sends drive commands every 100 ms (inside the 0.5 s deadman) until stopped.
class Driver {
 public:
  Driver(proto::Client& c, double left, double right) : client_(c) {
    (void)c.drive(0.0, 0.0);  // a stop needs a neutral command before motion
    thread_ = std::thread([this, left, right] {
      while (!stop_.load()) {
        (void)client_.drive(left, right);
        std::this_thread::sleep_for(100ms);
      }
    });
  }
  ~Driver() {
    stop_.store(true);
    thread_.join();
  }
  Driver(const Driver&) = delete;
  Driver& operator=(const Driver&) = delete;

 private:
  proto::Client& client_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(ObmsSerial, OperatorDrivesTheEmulatedBoardsAndTelemetryShowsTheMotion) {
  obms_test::TempDir dir("obms-serial");
  auto emu = start_emulator(dir);
  ASSERT_TRUE(emu) << "board-emu did not print ready";
  const auto config = write_file(dir.file("obms.toml"),
                                 boards_config(dir, "serial", dir.file("robot.mcm"), dir.file("robot.scm")));
  auto obms = start_obms(config);
  ASSERT_TRUE(obms);
  const auto port = serving_port(*obms);
  ASSERT_TRUE(port) << obms->output();

  auto op = connect(*port, proto::Role::control, "operator");
  auto mon = connect(*port, proto::Role::monitor, "monitor");
  ASSERT_TRUE(op && mon);
  EXPECT_EQ(op->welcome().raw["hal"], "serial");
  ASSERT_TRUE(op->subscribe(20.0));
  ASSERT_TRUE(mon->subscribe(10.0));

  // At rest: the SCM's sonars, all 7 of the description, within range.
  auto rest = telemetry_until(*op, [](const proto::Telemetry& t) { return t.mode == "idle" && t.sonar_m.size() == 7; }, 10s);
  ASSERT_TRUE(rest) << obms->output();
  for (double r : rest->sonar_m) {
    EXPECT_GE(r, 0.05);
    EXPECT_LE(r, 3.01);
  }
  EXPECT_FALSE(rest->fault.has_value());

  auto mode = op->set_mode("teleop");
  ASSERT_TRUE(mode) << mode.error().message;
  {
    // A gentle left turn: right wheel faster. The MCM's measured speeds and
    // the SCM's compass must follow it.
    Driver drive(*op, 2.0, 3.0);
    auto moving = telemetry_until(
        *op, [](const proto::Telemetry& t) { return t.wheel_meas_rad_s[0] > 1.0 && t.wheel_meas_rad_s[1] > 2.0; }, 10s);
    ASSERT_TRUE(moving) << "measured wheel speeds never followed the command\n" << obms->output();
    EXPECT_GT(moving->wheel_cmd_rad_s[1], moving->wheel_cmd_rad_s[0]);
    const double heading0 = moving->heading_deg;
    auto turned = telemetry_until(
        *op, [&](const proto::Telemetry& t) { return angle_diff_deg(t.heading_deg, heading0) > 5.0; }, 10s);
    ASSERT_TRUE(turned) << "the compass never showed the left turn";
    // The monitor sees the same motion.
    auto seen = telemetry_until(*mon, [](const proto::Telemetry& t) { return t.wheel_meas_rad_s[1] > 2.0; }, 5s);
    EXPECT_TRUE(seen);
  }
  // No more commands: the deadman brings the wheels to zero.
  auto stopped = telemetry_until(
      *op, [](const proto::Telemetry& t) { return t.wheel_cmd_rad_s[0] == 0.0 && t.wheel_cmd_rad_s[1] == 0.0; }, 10s);
  EXPECT_TRUE(stopped);
}

// The emulator breaks the line at `after_s`; obms must fault, zero the
// wheels, tell both clients, and come back with a reset once the emulator
// reports `back_event`.
void fault_and_recover(const std::vector<std::string>& fault_args, const std::string& back_event) {
  obms_test::TempDir dir("obms-serial");
  auto emu = start_emulator(dir, fault_args);
  ASSERT_TRUE(emu) << "board-emu did not print ready";
  const auto config = write_file(dir.file("obms.toml"),
                                 boards_config(dir, "boards", dir.file("robot.mcm"), dir.file("robot.scm")));
  auto obms = start_obms(config);
  ASSERT_TRUE(obms);
  const auto port = serving_port(*obms);
  ASSERT_TRUE(port) << obms->output();
  auto op = connect(*port, proto::Role::control, "operator");
  auto mon = connect(*port, proto::Role::monitor, "monitor");
  ASSERT_TRUE(op && mon);
  ASSERT_TRUE(op->subscribe(20.0));
  ASSERT_TRUE(mon->subscribe(20.0));
  ASSERT_TRUE(op->set_mode("teleop"));

  {
    Driver drive(*op, 2.5, 2.5);
    auto moving = telemetry_until(*op, [](const proto::Telemetry& t) { return t.wheel_cmd_rad_s[0] > 1.0; }, 10s);
    ASSERT_TRUE(moving) << "the operator's command never reached the wheels before the fault\n" << obms->output();
    // Still commanding when the line breaks: the fault must win.
    auto op_fault = op->wait_event("fault", 20s);
    ASSERT_TRUE(op_fault) << "no fault event for the operator\n" << obms->output();
    EXPECT_FALSE(op_fault->body["message"].get<std::string>().empty());
    auto mon_fault = mon->wait_event("fault", 5s);
    ASSERT_TRUE(mon_fault) << "no fault event for the monitor";
    for (proto::Client* c : {op.get(), mon.get()}) {
      c->clear_telemetry();
      auto t = telemetry_until(*c, [](const proto::Telemetry& x) { return x.mode == "fault"; }, 5s);
      ASSERT_TRUE(t);
      EXPECT_TRUE(t->fault.has_value());
      EXPECT_EQ(t->wheel_cmd_rad_s[0], 0.0);
      EXPECT_EQ(t->wheel_cmd_rad_s[1], 0.0);
    }
  }
  // The line comes back; a reset succeeds once the boards answer again
  // (before that it is refused with hal_fault, which we retry).
  ASSERT_TRUE(emu->wait_for("event " + back_event, 20s)) << emu->output();
  const auto deadline = Clock::now() + 15s;
  common::Result<proto::Json> reset = common::fail("hal_fault", "not tried");
  while (Clock::now() < deadline) {
    reset = op->request("reset");
    if (reset || reset.error().code != "hal_fault") break;
    std::this_thread::sleep_for(300ms);
  }
  ASSERT_TRUE(reset) << reset.error().code << ": " << reset.error().message << "\n" << obms->output();
  auto idle = telemetry_until(*mon, [](const proto::Telemetry& t) { return t.mode == "idle" && !t.fault; }, 5s);
  ASSERT_TRUE(idle);
  // And it drives again.
  ASSERT_TRUE(op->set_mode("teleop"));
  Driver drive(*op, 2.5, 2.5);
  auto again = telemetry_until(*op, [](const proto::Telemetry& t) { return t.wheel_meas_rad_s[0] > 1.0; }, 10s);
  EXPECT_TRUE(again) << "no motion after the reset\n" << obms->output();
}

TEST(ObmsSerial, SilentLineFaultsEveryClientStopsAndRecoversAfterReset) {
  fault_and_recover({"--silence-after", "4", "--silence-for", "2"}, "silence_end");
}

TEST(ObmsSerial, UnpluggedLineFaultsEveryClientStopsAndRecoversAfterReset) {
  fault_and_recover({"--unplug-after", "4", "--unplug-for", "2"}, "replug");
}

// Start-up errors: exit non-zero with one line naming what is wrong.
struct Failed {
  int status = -1;
  std::string output;
};

Failed run_to_exit(const std::vector<std::string>& args) {
  auto c = Child::spawn(args);
  if (!c) return {};
  auto st = c->wait_exit(30s);
  return Failed{st.value_or(-1), c->output()};
}

// The one output line holding every one of `words`.
bool one_line_names(const std::string& output, const std::vector<std::string>& words) {
  std::size_t begin = 0;
  while (begin < output.size()) {
    const auto end = output.find('\n', begin);
    const std::string line = output.substr(begin, end == std::string::npos ? std::string::npos : end - begin);
    bool all = true;
    for (const auto& w : words) all = all && line.find(w) != std::string::npos;
    if (all) return true;
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return false;
}

TEST(ObmsSerialStartup, MissingDeviceNamesTheBoardAndPath) {
  obms_test::TempDir dir("obms-serial");
  const std::string missing = dir.file("no-such-tty");
  const auto config = write_file(dir.file("obms.toml"), boards_config(dir, "serial", missing, missing + "2"));
  const auto r = run_to_exit({kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"});
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.status, -1) << "obms did not exit";
  EXPECT_TRUE(one_line_names(r.output, {"mcm", missing})) << r.output;
}

TEST(ObmsSerialStartup, DeviceThatIsNotASerialLineIsRefused) {
  obms_test::TempDir dir("obms-serial");
  const auto config = write_file(dir.file("obms.toml"), boards_config(dir, "serial", "/dev/null", "/dev/null"));
  const auto r = run_to_exit({kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"});
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.status, -1) << "obms did not exit";
  EXPECT_TRUE(one_line_names(r.output, {"mcm", "/dev/null"})) << r.output;
}

TEST(ObmsSerialStartup, WrongProtocolVersionNamesTheBoardAndDevice) {
  obms_test::TempDir dir("obms-serial");
  auto emu = start_emulator(dir, {"--mcm-protocol-version", "9"});
  ASSERT_TRUE(emu);
  const std::string mcm = dir.file("robot.mcm");
  const auto config = write_file(dir.file("obms.toml"), boards_config(dir, "serial", mcm, dir.file("robot.scm")));
  const auto r = run_to_exit({kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"});
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_NE(r.status, -1) << "obms did not exit";
  EXPECT_TRUE(one_line_names(r.output, {"mcm", mcm, "version", "9"})) << r.output;
}

TEST(ObmsSerialStartup, LockstepClockIsRefusedForRealBoards) {
  obms_test::TempDir dir("obms-serial");
  const auto config = write_file(dir.file("obms.toml"),
                                 boards_config(dir, "serial", dir.file("a"), dir.file("b")));
  const auto r = run_to_exit({kBin + "obms", "--config", config, "--clock", "lockstep", "--listen", "127.0.0.1:0"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(one_line_names(r.output, {"control.clock", "lockstep", "serial"})) << r.output;
}

TEST(ObmsSerialStartup, BadBoardTableNamesTheKey) {
  obms_test::TempDir dir("obms-serial");
  const auto config = write_file(dir.file("obms.toml"),
                                 "[hal]\nbackend = \"serial\"\n[hal.boards.mcm]\nkind = \"serial_mcm\"\n");
  const auto r = run_to_exit({kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"});
  EXPECT_EQ(r.status, 2) << r.output;
  EXPECT_TRUE(one_line_names(r.output, {config, "[hal.boards.mcm]", "device"})) << r.output;
}

// [hal.robot] and [hal.sim] reach the sim backend; typos stop start-up.
TEST(ObmsHalConfig, TypoInRobotOrSimTableIsAStartupErrorNamingTheKey) {
  obms_test::TempDir dir("obms-serial");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[hal.robot]\nwhel_radius_m = 0.1\n", "[hal.robot] unknown key 'whel_radius_m'"},
      {"[hal.sim]\nnoise_scael = 0\n", "[hal.sim] unknown key 'noise_scael'"},
      {"[hal.sim.pid]\nkpp = 1\n", "[hal.sim.pid] unknown key 'kpp'"},
      // A typo on the real-hardware path, whatever the backend (issue 12).
      {"[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\nbuad = 9600\n",
       "[hal.boards.mcm] unknown key 'buad'"},
      {"[hal.sim]\nseed = 3\n", "hal.sim.seed"},
      {"[hal.robot]\nwheel_radius_m = -1\n", "hal.robot.wheel_radius_m"},
  };
  for (const auto& [table, key] : cases) {
    const auto config = write_file(dir.file("obms.toml"), "[hal]\nbackend = \"sim\"\nworld = \"" + kWorld + "\"\n" + table);
    const auto r = run_to_exit({kBin + "obms", "--config", config, "--listen", "127.0.0.1:0"});
    EXPECT_EQ(r.status, 2) << table << r.output;
    EXPECT_TRUE(one_line_names(r.output, {config, key})) << table << r.output;
  }
}

TEST(ObmsHalConfig, RobotTableShapesTheSimulatedRobot) {
  obms_test::TempDir dir("obms-serial");
  const auto config = write_file(dir.file("obms.toml"),
                                 "[hal]\nbackend = \"sim\"\nworld = \"" + kWorld + "\"\n" +
                                     "[hal.robot]\nsonar_angles_deg = [-60, -30, 0, 30, 60]\nsonar_max_range_m = 2.0\n"
                                     "[hal.sim]\nnoise_scale = 0.0\n");
  auto obms = start_obms(config);
  ASSERT_TRUE(obms);
  const auto port = serving_port(*obms);
  ASSERT_TRUE(port) << obms->output();
  auto mon = connect(*port, proto::Role::monitor, "monitor");
  ASSERT_TRUE(mon);
  EXPECT_EQ(mon->welcome().raw["robot"]["sonar_count"], 5);
  ASSERT_TRUE(mon->subscribe(20.0));
  auto t = mon->next_telemetry(10s);
  ASSERT_TRUE(t);
  ASSERT_EQ(t->sonar_m.size(), 5u);
  for (double r : t->sonar_m) EXPECT_LE(r, 2.0 + 1e-9);
}

}  // namespace
