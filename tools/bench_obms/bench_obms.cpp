// bench_obms: the daemon under load, all on loopback, for a bounded time.
//   control-loop period jitter (p50/p99/max) at the configured rate with N
//   monitors subscribed at R Hz; drive-command-to-HAL latency (p50/p99) from
//   a control client (each drive sent at a random point of its period), next to a raw TCP round trip and an obms ping measured
//   in the same run; CPU share of obms's two threads (io + control).
// The daemon is the real one (TCP server, supervisor, control loop) on a
// timestamping HAL backend.
// --foxglove-clients N connects N Foxglove WebSocket clients to the bridge
// (proto/FOXGLOVE.md), each subscribed to every channel, so that jitter with
// and without them is compared in one build (issue 13).
// --ros2 publishes the ROS 2 topics over DDS on loopback (ros2/README.md),
// so that jitter with and without them is compared in one build.
// --ros2-stalled-reader PATH (with --ros2) starts tests/ros2's
// ros2_stalled_reader, a reliable KEEP_ALL Cyclone DDS subscriber of /odom,
// /tf and /battery_state that never takes a sample, and SIGSTOPs it once it
// has matched: a hung ROS 2 node that neither reads nor acknowledges.
// --camera-clients N connects N Foxglove clients subscribed to /obms/camera
// and its calibration only, with the simulated camera at --camera-rate Hz
// rendering the --world from a pose the bench robot moves along (issue 30);
// run the same command without --camera-clients (but with --world) for the
// baseline: the world and the moving truth are then the same, the camera off.
// --load N spins N busy threads at normal priority during the measured phase
// (a camera driver or a planner beside obms; issue 15); --realtime-priority,
// --lock-memory and --cpu-affinity set [control]'s real-time setup, so that
// jitter and overruns are compared with and without it in one build.

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <CLI/CLI.hpp>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>

#include "common/version.hpp"
#include "common/logging.hpp"
#include "obms/daemon.hpp"
#include "proto/client.hpp"
#include "tools/campaign/proc_stats.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0, Clock::time_point t) { return std::chrono::duration<double>(t - t0).count(); }

// Records when the control loop reads (tick starts) and writes (commands).
class TimestampRobot final : public hal::Robot, public hal::SimControl {
 public:
  /// With a world: frames carry a ground truth walking along x at 0.3 m/s
  /// (back and forth over 4 m), which the simulated camera renders from.
  bool with_truth = false;
  common::Result<void> place(const hal::Pose2D&) override { return {}; }
  void set_noise_scale(double) override {}
  void reseed(std::uint64_t) override {}
  [[nodiscard]] std::string world_name() const override { return "bench"; }
  TimestampRobot() {
    reads_.reserve(1 << 16);
    writes_.reserve(1 << 16);
  }
  const hal::RobotDescription& description() const noexcept override { return description_; }
  hal::Status read(common::Duration now, hal::SensorFrame& out) noexcept override {
    if (control_tid_ == 0) control_tid_ = static_cast<int>(::syscall(SYS_gettid));
    out = hal::SensorFrame{};
    out.t = now;
    out.sonar_count = description_.sonars.size();
    for (std::size_t i = 0; i < out.sonar_count; ++i) out.sonar_range_m[i] = 2.0;
    if (with_truth) {
      const double walked = std::fmod(0.3 * common::to_seconds(now), 8.0);
      out.truth = hal::Pose2D{1.0 + (walked < 4.0 ? walked : 8.0 - walked), 0.0, walked < 4.0 ? 0.0 : 3.14159};
    }
    std::lock_guard lock(mutex_);
    reads_.push_back(Clock::now());
    return hal::Status::ok;
  }
  hal::Status write(const hal::WheelCommand& cmd) noexcept override {
    std::lock_guard lock(mutex_);
    writes_.push_back({Clock::now(), cmd.left_rad_s});
    return hal::Status::ok;
  }
  hal::Status emergency_stop() noexcept override { return hal::Status::ok; }
  hal::Status reset_emergency_stop() noexcept override { return hal::Status::ok; }

  std::vector<Clock::time_point> reads() {
    std::lock_guard lock(mutex_);
    return reads_;
  }
  std::vector<std::pair<Clock::time_point, double>> writes() {
    std::lock_guard lock(mutex_);
    return writes_;
  }
  std::atomic<int> control_tid_{0};

 protected:
  common::Result<void> on_configure() override { return {}; }
  common::Result<void> on_activate() override { return {}; }
  common::Result<void> on_deactivate() override { return {}; }

 private:
  hal::RobotDescription description_;
  std::mutex mutex_;
  std::vector<Clock::time_point> reads_;
  std::vector<std::pair<Clock::time_point, double>> writes_;
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double idx = p * static_cast<double>(v.size() - 1);
  return v[static_cast<std::size_t>(std::lround(idx))];
}

// utime + stime of one thread [s].
double thread_cpu_s(int tid) { return campaign::cpu_seconds("/proc/self/task/" + std::to_string(tid) + "/stat"); }

// A one-thread TCP echo server on loopback: the raw round trip baseline.
class EchoServer {
 public:
  EchoServer() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a);
    ::listen(listen_fd_, 1);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] {
      const int c = ::accept(listen_fd_, nullptr, nullptr);
      const int one = 1;
      ::setsockopt(c, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
      char buf[256];
      for (;;) {
        const ssize_t n = ::recv(c, buf, sizeof buf, 0);
        if (n <= 0) break;
        if (::send(c, buf, static_cast<std::size_t>(n), 0) != n) break;
      }
      ::close(c);
    });
  }
  ~EchoServer() {
    thread_.join();
    ::close(listen_fd_);
  }
  std::uint16_t port() const { return port_; }

 private:
  int listen_fd_ = -1;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

// One Foxglove client on its own thread: handshake with the subprotocol,
// subscribe to every advertised channel, then read until obms closes it.
void foxglove_client(std::uint16_t port, std::atomic<std::uint64_t>& messages, std::atomic<std::uint64_t>& bytes,
                     std::atomic<int>& ready, bool camera_only = false) {
  namespace beast = boost::beast;
  namespace websocket = beast::websocket;
  try {
    boost::asio::io_context io;
    boost::asio::ip::tcp::socket sock(io);
    sock.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    websocket::stream<boost::asio::ip::tcp::socket> ws(std::move(sock));
    ws.set_option(websocket::stream_base::decorator([](websocket::request_type& req) {
      req.set(boost::beast::http::field::sec_websocket_protocol, "foxglove.websocket.v1");
    }));
    ws.handshake("127.0.0.1", "/");
    beast::flat_buffer buf;
    for (int i = 0; i < 2; ++i) {  // serverInfo, advertise
      ws.read(buf);
      const auto j = nlohmann::json::parse(beast::buffers_to_string(buf.data()), nullptr, false);
      buf.consume(buf.size());
      if (j.is_object() && j.value("op", "") == "advertise") {
        nlohmann::json subs = nlohmann::json::array();
        for (const auto& c : j["channels"]) {
          const std::string topic = c.value("topic", "");
          if (camera_only && topic != "/obms/camera" && topic != "/obms/camera_calibration") continue;
          subs.push_back({{"id", subs.size()}, {"channelId", c["id"]}});
        }
        ws.text(true);
        ws.write(boost::asio::buffer(nlohmann::json{{"op", "subscribe"}, {"subscriptions", subs}}.dump()));
      }
    }
    ready.fetch_add(1);
    for (;;) {
      const std::size_t n = ws.read(buf);
      buf.consume(buf.size());
      messages.fetch_add(1, std::memory_order_relaxed);
      bytes.fetch_add(n, std::memory_order_relaxed);
    }
  } catch (const std::exception&) {
    // obms closed the connection at shutdown: the client's work is done.
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_obms: control-loop jitter, command latency and CPU under monitor load (loopback)"};
  app.set_version_flag("--version", common::version_line("bench_obms"));
  int monitors = 64;
  double monitor_rate_hz = 50.0;
  double rate_hz = 20.0;
  double duration_s = 15.0;
  double drive_hz = 20.0;
  app.add_option("--monitors", monitors, "monitor clients")->check(CLI::Range(0, 1000));
  app.add_option("--monitor-rate", monitor_rate_hz, "telemetry rate each monitor asks for [Hz]");
  bool ros2_on = false;
  app.add_flag("--ros2", ros2_on, "publish the ROS 2 topics over DDS on 127.0.0.1 ([ros2], domain 231)");
  std::string stalled_reader;
  app.add_option("--ros2-stalled-reader", stalled_reader,
                 "with --ros2: start this ros2_stalled_reader (build/bin) and SIGSTOP it once matched");
  int foxglove_clients = 0;
  app.add_option("--foxglove-clients", foxglove_clients,
                 "Foxglove WebSocket clients on the bridge, each subscribed to every channel")
      ->check(CLI::Range(0, 1000));
  int camera_clients = 0;
  double camera_rate_hz = 10.0;
  std::string world;
  app.add_option("--camera-clients", camera_clients,
                 "Foxglove clients watching /obms/camera (and its calibration) only; turns the simulated camera on "
                 "(needs --world)")
      ->check(CLI::Range(0, 1000));
  app.add_option("--camera-rate", camera_rate_hz, "[camera] rate_hz while watched")->check(CLI::Range(0.5, 60.0));
  app.add_option("--world", world,
                 "a world file (etc/worlds/corridor.json): the bench robot's frames get a moving ground truth, the "
                 "simulated camera renders this world")
      ->check(CLI::ExistingFile);
  app.add_option("--rate", rate_hz, "control loop rate [Hz]");
  app.add_option("--duration", duration_s, "measured time [s]")->check(CLI::Range(1.0, 600.0));
  app.add_option("--drive-rate", drive_hz, "drive commands per second from the control client");
  bool drive_phase_locked = false;
  app.add_flag("--drive-phase-locked", drive_phase_locked,
               "send the drives at a fixed cadence (by default each is sent at a random point of its period, so "
               "that a drive rate equal to the control rate cannot lock on to one phase of the tick)");
  std::size_t save_units = 0;
  double save_every_s = 1.0;
  app.add_option("--save-units", save_units,
                 "load a network of this many units and model_save it every --save-every s during the run "
                 "(0 = no saves); preload libobms_slow_fsync.so for a slow disk")
      ->check(CLI::Range(0, 20000));
  app.add_option("--save-every", save_every_s, "seconds between model_save requests")->check(CLI::Range(0.05, 60.0));
  int load_threads = 0;
  int realtime_priority = 0;
  bool lock_memory = false;
  std::vector<int> cpu_affinity;
  app.add_option("--load", load_threads, "busy threads spinning at normal priority while measuring (CPU hogs)")
      ->check(CLI::Range(0, 256));
  app.add_option("--realtime-priority", realtime_priority,
                 "[control] realtime_priority: SCHED_FIFO priority of the control thread (0 = normal scheduling)")
      ->check(CLI::Range(0, obms::ControlConfig::kMaxRealtimePriority));
  int io_realtime_priority = 0;
  app.add_option("--io-realtime-priority", io_realtime_priority,
                 "[control] io_realtime_priority: SCHED_FIFO priority of the io thread (0 = normal scheduling)")
      ->check(CLI::Range(0, obms::ControlConfig::kMaxRealtimePriority));
  app.add_flag("--lock-memory", lock_memory, "[control] lock_memory: mlockall at start");
  app.add_option("--cpu-affinity", cpu_affinity, "[control] cpu_affinity: CPUs the control thread is pinned to")
      ->check(CLI::Range(0, obms::ControlConfig::kMaxCpu))
      ->delimiter(',');
  CLI11_PARSE(app, argc, argv);
  common::setup_logging("warn");

  obms::Config config;
  config.server.listen_port = 0;
  config.control.rate_hz = rate_hz;
  config.safety.limits_enabled = false;  // commanded value == written value, to match them up
  config.safety.max_wheel_speed_rad_s = 8.0;
  config.hal.backend = "bench";
  config.control.realtime_priority = realtime_priority;
  config.control.lock_memory = lock_memory;
  config.control.io_realtime_priority = io_realtime_priority;
  config.control.cpu_affinity = cpu_affinity;
  if (ros2_on) {
    config.ros2.enabled = true;
    config.ros2.domain_id = 231;
    config.ros2.interfaces = {"127.0.0.1"};
  }
  if (camera_clients > 0 && world.empty()) {
    std::fprintf(stderr, "bench_obms: --camera-clients needs --world (the simulated camera renders it)\n");
    return 1;
  }
  if (foxglove_clients > 0 || camera_clients > 0) {
    config.foxglove.enabled = true;
    config.foxglove.listen_port = 0;
    config.foxglove.max_clients = static_cast<std::size_t>(foxglove_clients + camera_clients) + 1;
  }
  if (!world.empty()) config.hal.world = world;
  if (camera_clients > 0) {
    config.camera.enabled = true;
    config.camera.backend = "sim";
    config.camera.rate_hz = camera_rate_hz;
    config.camera.record_rate_hz = 0.0;  // no database here: viewers only
  }
  const auto model_dir = std::filesystem::temp_directory_path() / ("bench_obms-" + std::to_string(::getpid()));
  config.model.dir = model_dir.string();
  auto robot_owner = std::make_unique<TimestampRobot>();
  TimestampRobot* robot = robot_owner.get();
  obms::Backend backend;
  robot->with_truth = !world.empty();
  backend.robot = std::move(robot_owner);
  backend.name = "bench";
  // A world makes it a simulated backend as far as obms can tell: the scene
  // and the sim camera load the world file, the camera reads the truth.
  if (!world.empty()) backend.sim = robot;
  obms::Daemon daemon(config, std::move(backend));
  if (auto r = daemon.start(); !r) {
    std::fprintf(stderr, "bench_obms: %s\n", r.error().message.c_str());
    return 1;
  }
  // The stalled subscriber: a process of its own (as a hung ROS 2 node is),
  // matched first, then stopped.
  pid_t stalled_pid = -1;
  if (!stalled_reader.empty()) {
    if (!ros2_on) {
      std::fprintf(stderr, "bench_obms: --ros2-stalled-reader needs --ros2\n");
      return 1;
    }
    int out[2];
    if (::pipe(out) != 0) return 1;
    const std::string domain = std::to_string(config.ros2.domain_id);  // before fork: the child only execs
    stalled_pid = ::fork();
    if (stalled_pid == 0) {
      ::dup2(out[1], STDOUT_FILENO);
      ::close(out[0]);
      ::close(out[1]);
      ::execl(stalled_reader.c_str(), stalled_reader.c_str(), domain.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    ::close(out[1]);
    pollfd pfd{out[0], POLLIN, 0};
    char line[64] = {};
    const bool got = ::poll(&pfd, 1, 30000) == 1 && ::read(out[0], line, sizeof line - 1) > 0 &&
                     std::string(line).rfind("matched", 0) == 0;
    ::close(out[0]);
    if (!got) {
      std::fprintf(stderr, "bench_obms: %s did not match obms's writers in 30 s\n", stalled_reader.c_str());
      ::kill(stalled_pid, SIGKILL);
      ::waitpid(stalled_pid, nullptr, 0);
      return 1;
    }
    ::kill(stalled_pid, SIGSTOP);
    std::printf("bench_obms: ros2_stalled_reader (pid %d) matched, then SIGSTOPped\n", static_cast<int>(stalled_pid));
  }
  std::atomic<int> io_tid{0};
  std::thread io([&] {
    io_tid = static_cast<int>(::syscall(SYS_gettid));
    daemon.run(false);
  });

  proto::ClientOptions mo;
  mo.port = daemon.port();
  mo.role = proto::Role::monitor;
  std::vector<std::unique_ptr<proto::Client>> mons;
  std::atomic<std::uint64_t> telemetry_received{0};
  for (int i = 0; i < monitors; ++i) {
    mo.name = "monitor" + std::to_string(i);
    auto c = proto::Client::connect(mo);
    if (!c) {
      std::fprintf(stderr, "bench_obms: monitor %d: %s\n", i, c.error().message.c_str());
      return 1;
    }
    (*c)->on_telemetry([&](const proto::Telemetry&) { telemetry_received.fetch_add(1); });
    if (!(*c)->subscribe(monitor_rate_hz)) return 1;
    mons.push_back(std::move(*c));
  }
  std::atomic<std::uint64_t> fox_messages{0};
  std::atomic<std::uint64_t> fox_bytes{0};
  std::atomic<int> fox_ready{0};
  std::vector<std::thread> fox;
  for (int i = 0; i < foxglove_clients; ++i) {
    fox.emplace_back(foxglove_client, daemon.foxglove_port(), std::ref(fox_messages), std::ref(fox_bytes),
                     std::ref(fox_ready), false);
  }
  std::atomic<std::uint64_t> cam_messages{0};
  std::atomic<std::uint64_t> cam_bytes{0};
  for (int i = 0; i < camera_clients; ++i) {
    fox.emplace_back(foxglove_client, daemon.foxglove_port(), std::ref(cam_messages), std::ref(cam_bytes),
                     std::ref(fox_ready), true);
  }
  const int fox_all = foxglove_clients + camera_clients;
  for (int i = 0; i < 100 && fox_ready.load() < fox_all; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  if (fox_ready.load() < fox_all) {
    std::fprintf(stderr, "bench_obms: only %d of %d Foxglove clients subscribed\n", fox_ready.load(), fox_all);
    return 1;
  }
  proto::ClientOptions co = mo;
  co.role = proto::Role::control;
  co.name = "bench-operator";
  auto ctl = proto::Client::connect(co);
  if (!ctl) {
    std::fprintf(stderr, "bench_obms: control: %s\n", ctl.error().message.c_str());
    return 1;
  }
  auto& cl = **ctl;
  if (save_units > 0) {
    // A large network, grown offline with the paper preset on random
    // readings (each one novel, so each one a unit), then loaded into obms.
    obms::LearningConfig lc = config.learning;
    lc.ran = learn::RanParams::paper();
    lc.reserve_units = save_units;
    obms::Learner big(robot->description(), lc, config.safety.max_wheel_speed_rad_s);
    std::mt19937_64 rng(1);
    std::uniform_real_distribution<double> range_m(0.1, 3.0);
    std::uniform_real_distribution<double> speed(-4.0, 4.0);
    hal::SensorFrame f;
    f.sonar_count = robot->description().sonars.size();
    for (std::size_t i = 0; big.units() < save_units && i < 50 * save_units; ++i) {
      for (std::size_t k = 0; k < f.sonar_count; ++k) f.sonar_range_m[k] = range_m(rng);
      learn::StepInfo info;
      (void)big.learn(f, hal::WheelCommand{speed(rng), speed(rng)}, info);
    }
    std::filesystem::create_directories(model_dir);
    if (auto s = big.save(model_dir / "big.json", nlohmann::json::object()); !s) {
      std::fprintf(stderr, "bench_obms: %s\n", s.error().message.c_str());
      return 1;
    }
    auto l = cl.request("model_load", {{"name", "big.json"}}, std::chrono::seconds(60));
    if (!l) {
      std::fprintf(stderr, "bench_obms: model_load: %s\n", l.error().message.c_str());
      return 1;
    }
    std::printf("bench_obms: loaded a network of %zu units (%ju bytes on disk)\n", big.units(),
                static_cast<std::uintmax_t>(std::filesystem::file_size(model_dir / "big.json")));
  }
  if (!cl.set_mode("teleop") || !cl.drive(0.0, 0.0)) return 1;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));

  EchoServer echo;
  const int echo_fd = ::socket(AF_INET, SOCK_STREAM, 0);
  {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(echo.port());
    ::connect(echo_fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
    const int one = 1;
    ::setsockopt(echo_fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  }

  // CPU hogs: plain busy loops at the default (normal) priority, started
  // just before the measured phase and stopped after it.
  std::atomic<bool> hogs_stop{false};
  std::vector<std::thread> hogs;
  for (int i = 0; i < load_threads; ++i) {
    hogs.emplace_back([&hogs_stop] {
      std::uint64_t spins = 0;
      while (!hogs_stop.load(std::memory_order_relaxed)) ++spins;
      volatile std::uint64_t sink = spins;  // keeps the loop from being optimised away
      (void)sink;
    });
  }

  // Measured phase.
  std::string loadavg;
  std::getline(std::ifstream("/proc/loadavg"), loadavg);
  const auto t0 = Clock::now();
  const std::uint64_t dds_written0 = daemon.ros2_publisher() ? daemon.ros2_publisher()->written() : 0;
  const std::uint64_t dds_dropped0 = daemon.ros2_publisher() ? daemon.ros2_publisher()->dropped_ticks() : 0;
  const std::uint64_t fox_messages0 = fox_messages.load();
  const std::uint64_t fox_bytes0 = fox_bytes.load();
  const std::uint64_t cam_messages0 = cam_messages.load();
  const std::uint64_t cam_bytes0 = cam_bytes.load();
  const double cpu0 = thread_cpu_s(io_tid) + thread_cpu_s(robot->control_tid_);
  const double io_cpu0 = thread_cpu_s(io_tid);
  std::vector<std::pair<Clock::time_point, double>> sent;  // send time, commanded left value
  std::vector<double> raw_rtt_s;
  std::vector<double> ping_rtt_s;
  const auto drive_period = std::chrono::duration<double>(1.0 / drive_hz);
  auto next = t0;
  // Each drive at a random point of its own period (seeded: the same
  // schedule every run). At a fixed cadence equal to the control rate the
  // drives keep one phase relative to the ticks, and the latency measured is
  // that phase, whatever it happens to be in a run, not the waiting time a
  // joystick's commands meet.
  std::mt19937_64 phase_rng(33);
  std::uniform_real_distribution<double> phase(0.0, 1.0);
  int k = 0;
  const std::string probe = "{\"type\":\"ping\"}\n";
  std::size_t saves_sent = 0;
  while (seconds_since(t0, Clock::now()) < duration_s) {
    // Unique small values so each HAL write identifies its command.
    const double value = 0.01 + 0.0001 * (k++ % 20000);
    const auto ts = Clock::now();
    if (!cl.drive(value, value)) break;
    sent.emplace_back(ts, value);
    if (k % 10 == 0) {
      const auto a = Clock::now();
      char buf[64];
      if (::send(echo_fd, probe.data(), probe.size(), 0) > 0) {
        std::size_t got = 0;
        while (got < probe.size()) {
          const ssize_t n = ::recv(echo_fd, buf, sizeof buf, 0);
          if (n <= 0) break;
          got += static_cast<std::size_t>(n);
        }
      }
      raw_rtt_s.push_back(seconds_since(a, Clock::now()));
      if (auto p = cl.ping()) ping_rtt_s.push_back(*p);
    }
    if (save_units > 0 && seconds_since(t0, Clock::now()) >= save_every_s * static_cast<double>(saves_sent)) {
      // Not waited for: the reply comes when the worker has written and synced the file.
      if (cl.send("model_save", {{"name", "saved.json"}})) ++saves_sent;
    }
    next += std::chrono::duration_cast<Clock::duration>(drive_period);
    const double at = drive_phase_locked ? 0.0 : phase(phase_rng);
    std::this_thread::sleep_until(next + std::chrono::duration_cast<Clock::duration>(drive_period * at));
  }
  const auto t1 = Clock::now();
  const std::uint64_t dds_written1 = daemon.ros2_publisher() ? daemon.ros2_publisher()->written() : 0;
  const std::uint64_t dds_dropped1 = daemon.ros2_publisher() ? daemon.ros2_publisher()->dropped_ticks() : 0;
  const double cpu1 = thread_cpu_s(io_tid) + thread_cpu_s(robot->control_tid_);
  const double io_cpu1 = thread_cpu_s(io_tid);
  const std::uint64_t fox_messages1 = fox_messages.load();
  const std::uint64_t fox_bytes1 = fox_bytes.load();
  const std::uint64_t cam_messages1 = cam_messages.load();
  const std::uint64_t cam_bytes1 = cam_bytes.load();
  hogs_stop = true;
  for (auto& h : hogs) h.join();
  // The loop's own view (status.loop): overruns and the real-time setup in force.
  proto::Json loop_status;
  if (auto st = cl.request("status")) loop_status = st->value("loop", proto::Json());
  ::close(echo_fd);

  // Period jitter from the tick start times inside the window.
  const auto reads = robot->reads();
  std::vector<double> dev_ms;
  std::vector<double> period_ms;
  for (std::size_t i = 1; i < reads.size(); ++i) {
    if (reads[i - 1] < t0 || reads[i] > t1) continue;
    const double p = std::chrono::duration<double, std::milli>(reads[i] - reads[i - 1]).count();
    period_ms.push_back(p);
    dev_ms.push_back(std::fabs(p - 1000.0 / rate_hz));
  }
  // Command latency: first HAL write carrying each commanded value.
  const auto writes = robot->writes();
  std::vector<double> lat_ms;
  std::size_t w = 0;
  for (const auto& [ts, value] : sent) {
    while (w < writes.size() && writes[w].first < ts) ++w;
    for (std::size_t j = w; j < writes.size() && j < w + 64; ++j) {
      if (writes[j].second == value) {
        lat_ms.push_back(std::chrono::duration<double, std::milli>(writes[j].first - ts).count());
        break;
      }
    }
  }
  const double wall = seconds_since(t0, t1);
  const std::uint64_t tele = telemetry_received.load();
  std::printf("bench_obms: %d monitors at %.0f Hz asked (effective %.0f Hz), control %.0f Hz, %.1f s measured\n",
              monitors, monitor_rate_hz, std::min(monitor_rate_hz, rate_hz), rate_hz, wall);
  std::printf("ros2: %s; /proc/loadavg at start: %s\n",
              !ros2_on ? "off" : (stalled_pid > 0 ? "on, a stalled (SIGSTOPped) reliable subscriber" : "on"),
              loadavg.c_str());
  if (ros2_on) {
    std::printf("ros2 publisher: %.0f DDS writes/s, %llu ticks dropped (queue full) while measured\n",
                static_cast<double>(dds_written1 - dds_written0) / seconds_since(t0, t1),
                static_cast<unsigned long long>(dds_dropped1 - dds_dropped0));
  }
  std::printf("load: %d busy threads; control thread: %s\n", load_threads,
              loop_status.is_object() ? loop_status["realtime"].dump().c_str() : "(no status)");
  if (loop_status.is_object()) {
    std::printf("status.loop: overruns %s  worst_late_ms %.3f (whole run, set-up included)\n",
                loop_status["overruns"].dump().c_str(), loop_status["worst_late_ms"].get<double>());
  }
  std::printf("control period [ms]: p50 %.3f  p99 %.3f  max %.3f  (n=%zu)\n", percentile(period_ms, 0.5),
              percentile(period_ms, 0.99), *std::max_element(period_ms.begin(), period_ms.end()), period_ms.size());
  std::printf("period jitter |period-%.1f| [ms]: p50 %.3f  p99 %.3f  max %.3f\n", 1000.0 / rate_hz,
              percentile(dev_ms, 0.5), percentile(dev_ms, 0.99), *std::max_element(dev_ms.begin(), dev_ms.end()));
  std::printf("drive->HAL write latency [ms]: p50 %.3f  p99 %.3f  (n=%zu of %zu commands; from the send to the first HAL write carrying it)\n",
              percentile(lat_ms, 0.5), percentile(lat_ms, 0.99), lat_ms.size(), sent.size());
  std::printf("raw TCP round trip [ms]: p50 %.3f  p99 %.3f   obms ping round trip [ms]: p50 %.3f  p99 %.3f\n",
              1e3 * percentile(raw_rtt_s, 0.5), 1e3 * percentile(raw_rtt_s, 0.99), 1e3 * percentile(ping_rtt_s, 0.5),
              1e3 * percentile(ping_rtt_s, 0.99));
  std::printf("telemetry delivered: %llu lines (%.0f lines/s)\n", static_cast<unsigned long long>(tele),
              static_cast<double>(tele) / wall);
  std::printf("obms CPU (io + control threads): %.1f %% of one core (io thread %.1f %%)\n", 100.0 * (cpu1 - cpu0) / wall,
              100.0 * (io_cpu1 - io_cpu0) / wall);
  if (foxglove_clients > 0) {
    std::printf("foxglove: %d clients, every channel: %.0f messages/s (%.0f per client), %.2f MB/s\n",
                foxglove_clients, static_cast<double>(fox_messages1 - fox_messages0) / wall,
                static_cast<double>(fox_messages1 - fox_messages0) / wall / foxglove_clients,
                static_cast<double>(fox_bytes1 - fox_bytes0) / wall / 1e6);
  }
  if (camera_clients > 0) {
    // Each frame is two messages per viewer: the image and its calibration.
    std::printf("camera: %d viewers of /obms/camera at %.0f Hz: %.1f messages/s per viewer, %.0f bytes/s per viewer, "
                "%.0f bytes/s to all (WebSocket payloads)\n",
                camera_clients, camera_rate_hz,
                static_cast<double>(cam_messages1 - cam_messages0) / wall / camera_clients,
                static_cast<double>(cam_bytes1 - cam_bytes0) / wall / camera_clients,
                static_cast<double>(cam_bytes1 - cam_bytes0) / wall);
  }
  if (save_units > 0) {
    const char* slow = std::getenv("OBMS_SLOW_FSYNC_MS");
    const bool preloaded = std::getenv("LD_PRELOAD") != nullptr;
    std::printf("model_save requests during the run: %zu (%zu units each; fsync delay %s)\n", saves_sent, save_units,
                preloaded ? (slow != nullptr ? slow : "200 ms") : "none, no slow_fsync preloaded");
  }
  std::error_code ec;
  std::filesystem::remove_all(model_dir, ec);

  mons.clear();
  ctl->reset();
  daemon.request_shutdown("bench done");
  io.join();
  if (stalled_pid > 0) {
    ::kill(stalled_pid, SIGKILL);  // ours: started above
    ::waitpid(stalled_pid, nullptr, 0);
  }
  for (auto& t : fox) t.join();  // obms closed them at shutdown
  return 0;
}
