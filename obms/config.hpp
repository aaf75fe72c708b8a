#pragma once
// obms settings: etc/obms.toml documents every key. Loaded with toml++,
// checked strictly (an unknown key is an error naming it), then the command
// line overrides single values.

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <toml++/toml.h>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "learn/kernel.hpp"
#include "learn/ran.hpp"
#include "obms/control/odometry.hpp"
#include "obms/control/power_config.hpp"
#include "sim/simulation.hpp"

namespace obms {

/// How the control clock runs.
enum class ClockKind : std::uint8_t { real, lockstep };
/// What a lock-step clock does while no client lock-steps it.
enum class FreeRun : std::uint8_t { realtime, fast, pause };

/// [server]
struct ServerConfig {
  std::string listen_host = "127.0.0.1";   ///< address to bind
  std::uint16_t listen_port = 7411;        ///< TCP port (0 = ephemeral, tests)
  std::size_t max_line_bytes = 65536;      ///< framing limit [bytes]
  std::size_t send_queue_telemetry = 64;   ///< queued telemetry per client before the oldest is lost
  std::size_t send_queue_hard_max = 1024;  ///< queued replies/events per client before it is dropped
  /// A client's requests pending (unanswered by the control loop, or their
  /// replies unsent) beyond which its connection is no longer read.
  std::size_t max_requests_in_flight = 256;
  double handshake_timeout_s = 10.0;       ///< [s] real time to finish hello/auth
  std::size_t max_clients = 256;           ///< connections beyond are refused
  /// Connections that have not finished hello/auth, in all and from one
  /// address; one more closes the oldest unfinished one of the address with
  /// the most (obms/net/session_manager.hpp).
  std::size_t max_unauthenticated = 64;
  std::size_t max_unauthenticated_per_address = 16;
  /// [s] the handshake timeout for new connections while half of
  /// max_unauthenticated or more are unfinished (a flood).
  double handshake_timeout_busy_s = 2.0;
  bool allow_takeover = true;              ///< hello.takeover may take the lease
  bool monitor_may_estop = true;           ///< monitors may send estop (PROTOCOL.md section 4: a stop only ever stops)
  std::size_t send_buffer_bytes = 65536;   ///< SO_SNDBUF of each client socket [bytes]; 0 = kernel default (autotuned)
};

/// [foxglove]: the Foxglove WebSocket bridge (proto/FOXGLOVE.md), monitor-only.
struct FoxgloveConfig {
  bool enabled = false;                    ///< serve it (also `obms --foxglove HOST:PORT`)
  std::string listen_host = "127.0.0.1";   ///< address to bind; beyond loopback exposes telemetry unauthenticated
  std::uint16_t listen_port = 8765;        ///< Foxglove's default port (0 = ephemeral, tests)
  double rate_hz = 0.0;                    ///< messages per channel per second; 0 = every tick
  std::size_t queue_messages = 256;        ///< queued messages per client before the oldest data is lost
  std::size_t max_clients = 64;            ///< connections beyond are refused
  std::size_t max_message_bytes = 65536;   ///< a larger client frame closes that connection (1009)
  /// SO_SNDBUF of each client socket [bytes]; 0 = kernel default. Small, so
  /// a slow client's backlog waits in the queue that drops the oldest, not
  /// in megabytes of kernel buffer that deliver stale data late.
  std::size_t send_buffer_bytes = 65536;
  // What one client can make the bridge do (proto/FOXGLOVE.md, "Limits"):
  std::size_t max_subscriptions = 256;          ///< subscriptions per connection; more are refused (status)
  std::size_t max_subscriptions_per_op = 256;   ///< entries in one subscribe; a larger one is refused whole (status)
  std::size_t tick_messages_per_client = 64;    ///< data messages per tick per connection; the rest of the tick's are dropped
  std::size_t tick_bytes_per_client = 262144;   ///< data bytes per tick per connection; the rest of the tick's are dropped
  double tick_budget_ms = 10.0;                 ///< [ms] fan-out CPU time per tick; clients left over go first next tick
  double idle_timeout_s = 30.0;                 ///< [s] a client that answers no ping for this long is closed
};

/// [camera]: the image module (issue 30; obms/camera/camera_pipeline.hpp).
/// Frames are captured and JPEG-encoded on a thread of their own, only while
/// a viewer (a Foxglove or web client on /obms/camera) subscribes.
struct CameraConfig {
  bool enabled = false;               ///< capture at all (also `obms --camera BACKEND`)
  std::string backend = "sim";        ///< "sim" (the simulator's world), "v4l2" (a device), "none"
  std::string device = "/dev/video0"; ///< v4l2: the device
  std::uint32_t width = 320;          ///< [px]
  std::uint32_t height = 240;         ///< [px]
  double rate_hz = 10.0;              ///< frames per second while someone watches, in (0, 60]
  int jpeg_quality = 80;              ///< libjpeg quality, 1..100
  /// Frames per second recorded into the store's session (with --db), in
  /// [0, rate_hz]; 0 = none. While > 0 and a session is open, the camera
  /// captures at this rate even when nobody watches.
  double record_rate_hz = 2.0;
  double record_budget_mb = 512.0;    ///< [MiB] JPEG bytes the database may hold; reached: recording frames stops; 0 = no limit
  /// The camera's mount on the robot (base_link -> camera in /tf): position
  /// [m] (x forward, y left, z up from the floor under the body centre), yaw
  /// [deg] (counter-clockwise from forward) and pitch [deg] (positive looks down).
  double mount_x_m = 0.2;
  double mount_y_m = 0.0;
  double mount_z_m = 0.5;
  double mount_yaw_deg = 0.0;
  double mount_pitch_deg = 0.0;
};

/// [mqtt]: publishing to a fleet broker (proto/MQTT.md). Never on the control
/// thread's path; control never goes through the broker.
struct MqttConfig {
  bool enabled = false;                    ///< publish (also `obms --mqtt HOST:PORT`)
  std::string broker_host = "127.0.0.1";   ///< broker address
  std::uint16_t broker_port = 1883;        ///< 1883 plain, usually 8883 with TLS
  std::string name;                        ///< the robot's name in topics; "" = the hostname
  std::string topic_prefix = "obms";       ///< topics are <prefix>/<name>/{status,telemetry,events}
  double telemetry_rate_hz = 5.0;          ///< telemetry decimated to this rate (0 = none)
  double status_interval_s = 5.0;          ///< status is published on change and this often
  double keepalive_s = 10.0;               ///< MQTT keepalive; the broker sends the last will after 1.5 x this
  double reconnect_min_s = 0.5;            ///< first reconnect delay; doubles up to reconnect_max_s
  double reconnect_max_s = 30.0;
  std::size_t event_queue = 1024;          ///< events kept while the broker is away; overflow is counted
  std::string tls_ca_file;                 ///< TLS on when set (server verified against it)
  std::string tls_cert_file;               ///< client certificate (optional, with tls_key_file)
  std::string tls_key_file;
  std::string username;                    ///< "" = anonymous
  std::string password;                    ///< read from password_file (refused when others can read it)
};

/// [ros2]: ROS 2 topics over DDS (ros2/README.md). DDS without SROS2 has
/// no authentication: anyone on the allowed networks sees the topics.
struct Ros2Config {
  bool enabled = false;                 ///< publish the ROS 2 topics
  int domain_id = 0;                    ///< DDS domain (ROS_DOMAIN_ID), 0..232
  std::vector<std::string> interfaces;  ///< IPv4 addresses DDS may use; empty = every interface
  bool cmd_vel = false;                 ///< /cmd_vel drives the robot, as an operator under the lease
  bool allow_takeover = false;          ///< /cmd_vel may take the lease from its holder ([server] allow_takeover too)
};

/// [auth]
struct AuthConfig {
  std::string control_token;  ///< empty = control clients need no token
  std::string monitor_token;  ///< empty = monitors need no token
};

/// [control]
struct ControlConfig {
  double rate_hz = 20.0;                   ///< [Hz] control loop rate
  ClockKind clock = ClockKind::real;       ///< real or lockstep (simulated backends only)
  FreeRun lockstep_free_run = FreeRun::realtime;  ///< lock-step clock without a lock-step client
  double watchdog_s = 0.0;                 ///< [s] WATCHDOG=1 interval; 0 = from WATCHDOG_USEC or 1 s
  /// [s] real time: a drive stamped with sent_ms that spent longer than this
  /// on the link (beyond its fastest recent trip) is refused as late_command
  /// (obms/control/transit_delay.hpp); 0 = never refused.
  double max_command_age_s = 0.3;
  /// [s] real time: a lease holder from which nothing arrived this long
  /// loses the lease, "timed_out" (obms/control/holder_liveness.hpp); 0 =
  /// never (a half-open link then keeps the lease until TCP gives up).
  double holder_silence_timeout_s = 3.0;
  /// Real-time setup of the control thread (obms/realtime.hpp), real clock
  /// only; a privilege that is missing is logged and the loop runs without.
  /// SCHED_FIFO priority of the control thread, 1..kMaxRealtimePriority; 0 =
  /// normal scheduling (SCHED_OTHER).
  int realtime_priority = 0;
  /// SCHED_FIFO priority of the io thread (the one that reads and decodes
  /// the operator's drive before it wakes the control thread), 0 = normal.
  /// Below realtime_priority when both are set: the io thread must never
  /// preempt a tick (checked at parse). Issue 33: on a busy PC a drive
  /// otherwise waits for a core in the io thread for 10-20 ms.
  int io_realtime_priority = 0;
  /// mlockall(MCL_CURRENT | MCL_FUTURE) at start: no page of obms is ever
  /// paged out (a page fault to disk inside a tick would cost milliseconds).
  bool lock_memory = false;
  /// CPU numbers (0-based, as in /proc/cpuinfo) the control thread may run
  /// on; empty = any CPU.
  std::vector<int> cpu_affinity;
  static constexpr int kMaxRealtimePriority = 99;  ///< SCHED_FIFO's highest priority on Linux
  static constexpr int kMaxCpu = 1023;             ///< CPU_SETSIZE - 1: the highest CPU a cpu_set_t holds
};

/// [safety]
struct SafetyConfig {
  double deadman_s = 0.5;                  ///< [s] a drive command is in force this long
  double neutral_rad_s = 0.05;             ///< [rad/s] |cmd| below this counts as neutral
  bool limits_enabled = true;              ///< speed and acceleration limiting
  double max_wheel_speed_rad_s = 6.0;      ///< [rad/s] clipped to the robot's own limit too
  double max_wheel_accel_rad_s2 = 12.0;    ///< [rad/s^2]
};

/// Largest [learning] stop_neighbours (the vote's fixed-size buffer).
inline constexpr std::size_t kMaxStopNeighbours = 64;

/// [learning]
struct LearningConfig {
  bool on_at_start = false;                ///< learning flag at start
  bool compass = false;                    ///< network inputs: sonars (+ compass)
  bool compass_sincos = false;             ///< compass as sin/cos instead of the paper's raw angle
  /// The compass input measured from the heading at the start of each run
  /// (entering teleop or autonomous from a mode that holds still) instead
  /// of from the world's north: a room turned as a whole then reads the same.
  bool compass_from_start = false;
  std::size_t reserve_units = 4096;        ///< units preallocated so learning does not allocate
  bool mirror = false;                     ///< also learn each observation mirrored left-right (symmetric sonar ring)
  /// [m] sonar inputs are scaled over [min_range_m, this] and read as "far"
  /// beyond it; 0 = each sonar's max_range_m (the paper's scaling)
  double sonar_horizon_m = 0.0;
  /// [m] > 0: one more network input, the distance driven since the run
  /// began (measured wheel speeds integrated over the frames' times),
  /// scaled over [0, this]: where the robot is in its task, for places that
  /// look alike (issue 28; learn/README.md). 0 = off
  double progress_m = 0.0;
  /// What the network learns from the operator ([learning] target):
  /// true = "limited", the command after the speed clip and slew limit
  /// (issue 28, the default); false = "command", the command as sent
  /// (before issue 28; reproduces the paper preset's earlier figures)
  bool target_limited = true;
  /// A third network output, "stop" (issue 28; learn/README.md, "The stop
  /// output"): trained as 1 on every learned tick whose taught command is
  /// neutral (both wheels within stop_neutral_rad_s of 0: the person holds
  /// the robot still) and 0 otherwise. While its prediction exceeds
  /// stop_threshold the wheels are commanded 0, a switch the blended wheel
  /// outputs cannot express. false = the paper's two outputs
  bool stop_output = false;
  double stop_threshold = 0.5;             ///< [1] the stop output above this commands zero, in (0, 1)
  double stop_neutral_rad_s = 0.05;        ///< [rad/s] a taught wheel command this small counts as "held still"
  /// How the stop is decided: 0 = the network's stop output > stop_threshold;
  /// k > 0 = the fraction of held-still samples among the k kept samples
  /// nearest to the input > stop_threshold (a local vote, no blending)
  std::size_t stop_neighbours = 0;
  /// [learning] kernel: which implementation computes the RBF kernel for the
  /// whole process (learn/kernel.hpp). nullopt = "auto" (vectorised where the
  /// CPU has AVX2/FMA); scalar = the specification's arithmetic bit for bit,
  /// which the paper preset's figures were taken with (the vectorised one
  /// differs by about 1e-15, enough to change a long run's allocations)
  std::optional<learn::Kernel> kernel;
  std::string preset = "paper";            ///< [learning.ran] preset the values start from (paper, platt, teach)
  learn::RanParams ran = learn::RanParams::paper();  ///< [learning.ran] parameters
};

/// [teaching]: DART-style noise injection while the operator teaches
/// (obms/modes/perturbation.hpp). Fractions are of the maximum wheel speed,
/// [safety] max_wheel_speed_rad_s capped by the robot's.
struct TeachingConfig {
  static constexpr double kMaxFraction = 0.5;   ///< upper end of perturb_turn and perturb_max
  static constexpr double kMaxTauS = 3600.0;    ///< [s] upper end of perturb_tau_s
  static constexpr double kDefaultMaxFactor = 2.5;  ///< perturb_max defaults to this x perturb_turn
  double perturb_turn = 0.0;                    ///< sigma of the turn perturbation; 0 = off
  double perturb_tau_s = 0.3;                   ///< [s] time constant of the Ornstein-Uhlenbeck process
  std::optional<double> perturb_max;            ///< bound on |d|; none = min(2.5 x perturb_turn, 0.5)
  std::uint64_t perturb_seed = 1;               ///< seed of the perturbation's RNG
  /// The bound in force (fraction): perturb_max, or its default.
  [[nodiscard]] double effective_max() const noexcept {
    if (perturb_max) return *perturb_max;
    const double d = kDefaultMaxFactor * perturb_turn;
    return d < kMaxFraction ? d : kMaxFraction;
  }
  friend bool operator==(const TeachingConfig&, const TeachingConfig&) = default;
};

/// [model]
struct ModelConfig {
  std::string dir = "/var/lib/obms/models";  ///< where model_save/model_load names live
  std::string load_at_start;                 ///< model name loaded at start ("" = fresh network)
};

/// [hal]
struct HalConfig {
  std::string backend = "sim";             ///< sim, fake, serial (= boards) (obms/backends.cpp)
  std::string world;                       ///< sim: world file
  std::uint64_t seed = 1;                  ///< sim: noise seed
  std::size_t start = 0;                   ///< sim: index into the world's starts
  toml::table robot;                       ///< [hal.robot] as written
  toml::table sim;                         ///< [hal.sim] as written
  toml::table boards;                      ///< [hal.boards.*] as written (serial backend, hal/boards/README.md)
  hal::RobotDescription description;       ///< parsed [hal.robot] (hal::config::parse_robot), every backend
  sim::SimOptions sim_options;             ///< parsed [hal.sim] (hal::config::parse_sim), sim backend
};

/// [store]
struct StoreConfig {
  std::string db;  ///< SQLite file; "" = no recording
  bool auto_session = true;  ///< open a session at start-up (else only on session_start)
  std::int64_t max_page_count = 0;  ///< size cap in SQLite pages, 0 = none (a test/limit setting)
  int retry_attempts = 4;             ///< replays of a batch that failed on a lock before store_fault
  int retry_initial_backoff_ms = 100; ///< [ms] wait before the first replay, doubled per attempt
  int retry_max_backoff_ms = 2000;    ///< [ms] cap of that wait
};

/// Everything.
struct Config {
  ServerConfig server;
  FoxgloveConfig foxglove;
  MqttConfig mqtt;
  Ros2Config ros2;
  AuthConfig auth;
  ControlConfig control;
  SafetyConfig safety;
  LearningConfig learning;
  TeachingConfig teaching;
  OdometryOptions odometry;  ///< [odometry]
  ModelConfig model;
  HalConfig hal;
  StoreConfig store;
  PowerConfig power;  ///< [power] (obms/control/power_config.hpp)
  CameraConfig camera;  ///< [camera]
  std::string log_level = "info";  ///< [log] level
  std::string source = "(defaults)";  ///< where it came from, for messages
};

/// Parses TOML text; errors ("bad_config") name the source, key and value.
/// Relative paths in it (hal.world, store.db, model.dir, the auth token
/// files, the mqtt TLS and password files, a board's device or bus) are
/// joined to `base_dir`, the directory of the file the text came from
/// (common::resolve_path); with no `base_dir` they stay as written.
[[nodiscard]] common::Result<Config> parse_config(std::string_view toml_text, std::string_view source,
                                                  const std::string& base_dir = {});
/// Checks [teaching] values; the error message names the key (perturb_turn,
/// perturb_tau_s, perturb_max) and the value, without a prefix.
[[nodiscard]] common::Result<void> check_teaching(const TeachingConfig& teaching);
/// Reads and parses a file ("io" when it cannot be read); its relative paths
/// are relative to the file's directory, whatever the working directory.
[[nodiscard]] common::Result<Config> load_config(const std::string& path);
/// Splits "HOST:PORT" ("[::1]:7411" for IPv6); errors name the text.
[[nodiscard]] common::Result<std::pair<std::string, std::uint16_t>> split_host_port(std::string_view host_port);
/// [server] listen from "HOST:PORT" (split_host_port).
[[nodiscard]] common::Result<void> apply_listen(Config& config, std::string_view host_port);
/// [mqtt] broker from "HOST:PORT", and enables publishing.
[[nodiscard]] common::Result<void> apply_mqtt_broker(Config& config, std::string_view host_port);
/// [foxglove] listen from "HOST:PORT", and enables the bridge.
[[nodiscard]] common::Result<void> apply_foxglove_listen(Config& config, std::string_view host_port);
/// Final cross-field checks (rates > 0, lockstep needs the sim backend, ...).
[[nodiscard]] common::Result<void> validate(const Config& config);
/// "real"/"lockstep".
[[nodiscard]] const char* to_string(ClockKind k) noexcept;

}  // namespace obms
