#pragma once
// The whole daemon as an object: built from a Config and a Backend in main()
// (or in a test), it owns the clock, blackboard, learner, supervisor, control
// thread and TCP server. run() serves on the calling thread (the io thread)
// until SIGTERM/SIGINT or request_shutdown(): then the wheels are zeroed,
// clients are told, and run() returns. The watchers (Foxglove bridge, MQTT
// publisher) run on a thread of their own, fed by the server through a
// WatcherFeed, so that they cannot take the TCP clients' time.

#include <atomic>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include <boost/asio.hpp>

#include "common/clock.hpp"
#include "obms/backends.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control_loop.hpp"
#include "obms/learner.hpp"
#include "obms/modes/registry.hpp"
#include "obms/net/foxglove_bridge.hpp"
#include "obms/net/mqtt_publisher.hpp"
#include "obms/net/watcher_feed.hpp"
#include "obms/notify.hpp"
#include "ros2/publisher.hpp"
#include "obms/control/recording.hpp"
#include "obms/net/server.hpp"
#include "obms/control/supervisor.hpp"

namespace obms {

class CameraPipeline;
class ReplayFrames;
struct JpegFrame;

/// What the control port's exposure and the tokens allow (issue 27): the
/// control port reachable beyond loopback without a control token would let
/// anyone who reaches it drive the robot, whatever else is set.
enum class ListenVerdict : std::uint8_t {
  serve,              ///< as configured
  loopback_fallback,  ///< no token at all and a non-loopback address: served on 127.0.0.1 instead (logged loudly)
  refuse,             ///< a monitor token but no control token, beyond loopback: obms does not start
};
/// Decides for `config` ([server] listen_host, [auth] tokens). Pure.
[[nodiscard]] ListenVerdict listen_verdict(const Config& config);
/// Why obms refuses to start under ListenVerdict::refuse (names the file and keys).
[[nodiscard]] std::string listen_refusal(const Config& config);
/// Whether `host` (an address or "localhost") is a loopback address.
[[nodiscard]] bool is_loopback_host(const std::string& host);

class Daemon {
 public:
  /// Builds everything; nothing runs yet. `sink` (the store) may be null.
  /// `modes` is built by the caller (main, a test): the built-ins and any
  /// user modes; attach_store() adds replay.
  Daemon(Config config, Backend backend, store::SampleSink* sink = nullptr,
         ModeRegistry modes = ModeRegistry::with_builtins());
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Robot configured and activated, socket bound, control thread running.
  [[nodiscard]] common::Result<void> start();
  /// Serves until shutdown (handles SIGTERM/SIGINT when handle_signals).
  void run(bool handle_signals);
  /// Thread-safe: asks run() to shut down cleanly.
  void request_shutdown(std::string reason);
  /// The bound TCP port (after start()).
  [[nodiscard]] std::uint16_t port() const { return server_->port(); }
  /// The Foxglove bridge's port (after start()); 0 when it is off.
  [[nodiscard]] std::uint16_t foxglove_port() const { return bridge_ ? bridge_->port() : 0; }
  /// The ROS 2 publisher (after start(), with [ros2] enabled; else null):
  /// its counters, for benchmarks.
  [[nodiscard]] const ros2::Publisher* ros2_publisher() const noexcept { return ros2_.get(); }
  /// The configuration in force (after loopback enforcement).
  [[nodiscard]] const Config& config() const noexcept { return config_; }
  /// Called after the wheels were zeroed at shutdown, before clients are
  /// told (the store flushes here).
  void on_stopped(std::function<void()> callback) { on_stopped_ = std::move(callback); }
  /// Records sessions into `store` and serves session_*, replay and retrain
  /// (obms/recording.hpp). Call before start(); `store` outlives the Daemon.
  void attach_store(store::Store& store, std::string world_json);

 private:
  void shutdown_now(const std::string& reason);
  void stop_watchers();  ///< ends and joins the watchers' thread (idempotent)
  /// [camera]: builds and starts the pipeline, and adds it to the bridge's
  /// facts; any problem is a warning and no camera.
  void start_camera(foxglove::BridgeFacts& facts);
  /// Camera thread: records `frame` into the store's open session at
  /// [camera] record_rate_hz; the budget reached is one event to every client.
  void record_frame(const JpegFrame& frame);

  Config config_;
  Backend backend_;
  std::unique_ptr<common::Clock> clock_;
  common::SimClock* sim_clock_ = nullptr;
  Blackboard board_;
  ModeRegistry modes_;
  std::unique_ptr<Learner> learner_;
  std::unique_ptr<Supervisor> supervisor_;
  boost::asio::io_context io_;
  // Declared before the watchers: their sockets and handlers go first.
  boost::asio::io_context watchers_io_;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> watchers_work_;
  std::thread watchers_thread_;
  std::unique_ptr<Server> server_;
  std::unique_ptr<FoxgloveBridge> bridge_;
  std::unique_ptr<MqttPublisher> mqtt_;
  std::unique_ptr<ros2::Publisher> ros2_;  ///< set in start() with [ros2] enabled; fed from the watchers' thread
  std::int64_t unix_ns_at_zero_ = 0;       ///< [ns] Unix time of the control clock's zero (wall-clock stamps)
  std::unique_ptr<WatcherFeed> feed_;
  /// [camera]: its capture thread feeds the bridge (obms/camera/camera_pipeline.hpp;
  /// forward-declared so this header does not pull the camera in).
  std::unique_ptr<CameraPipeline> camera_;
  /// The camera's viewers: the bridge's subscriptions of /obms/camera plus
  /// the DDS readers matched to the ROS 2 image topic (each side reports its
  /// own count, on its own thread; the camera captures while the sum > 0).
  struct CameraViewers {
    std::mutex mutex;
    std::size_t bridge = 0;
    std::size_t ros2 = 0;
  };
  CameraViewers camera_viewers_;
  void set_camera_viewers(bool from_ros2, std::size_t n);
  std::optional<ros2::CameraFacts> ros2_camera_;  ///< the camera's facts for the ROS 2 topics (camera opened)
  std::atomic<store::Store*> frame_store_{nullptr};  ///< where record_frame() writes (attach_store)
  common::Duration last_recorded_t_{0};  ///< camera thread: capture time of the last frame recorded
  bool any_recorded_ = false;            ///< camera thread
  bool budget_announced_ = false;        ///< camera thread: the camera_recording event was sent
  /// Watchers' thread: the recorded frames of a replay (attach_store), and
  /// whether one runs (live frames are held back meanwhile).
  std::unique_ptr<ReplayFrames> replay_frames_;
  bool replaying_ = false;
  SystemdNotifier notifier_;
  std::unique_ptr<ControlLoop> loop_;
  boost::asio::signal_set signals_;
  bool shutting_down_ = false;
  std::atomic<int> io_priority_{0};  ///< the io thread's SCHED_FIFO priority in force (status.loop.realtime)
  std::function<void()> on_stopped_;
  std::unique_ptr<Recording> recording_;  // last: its worker is stopped first
};

}  // namespace obms
