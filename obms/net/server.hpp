#pragma once
// The Communication level: one Boost.Asio io_context thread serving every
// client over TCP (PROTOCOL.md). Sessions follow Asio's chat_server: each is
// enable_shared_from_this, one write in flight, a bounded queue behind it in
// which a slow client loses its oldest telemetry (never replies, errors or
// events). The control thread wakes the io thread through an eventfd after
// each tick; nothing but the Blackboard is shared.

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <array>
#include <vector>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/posix/stream_descriptor.hpp>
#include <boost/asio/steady_timer.hpp>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/net/lease_keeper.hpp"
#include "obms/net/reply_encoder.hpp"
#include "obms/net/request_router.hpp"
#include "obms/net/session_manager.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"

namespace obms {

namespace asio = boost::asio;

/// Static facts the server tells clients (welcome).
struct ServerInfo {
  std::string hal;                      ///< backend name
  std::optional<std::string> world;     ///< simulated world name
  std::vector<std::array<double, 3>> world_starts;  ///< simulated: its starts [m, m, deg] (welcome.world_starts)
  bool simulated = false;               ///< sim_* requests available
  hal::RobotDescription robot;          ///< body and sensors
  double max_wheel_speed_rad_s = 0.0;   ///< limit in force [rad/s]
  double max_wheel_accel_rad_s2 = 0.0;  ///< limit in force [rad/s^2]
  std::vector<std::string> modes;       ///< every mode name (estop, fault included)
  std::vector<std::string> drive_modes; ///< modes accepting drive commands
};

class ModeRegistry;
class MqttPublisher;
class WatcherFeed;

/// The TCP side of the communication level, after Asio's http server: the
/// acceptor and the control loop's wake-up are here, and each concern has
/// one owner it delegates to:
///   the sessions, their fan-out and the pre-handshake caps -> SessionManager
///   where a request goes, decoded and typed              -> RequestRouter
///   who holds the operator lease                         -> LeaseKeeper
///   one connection's reading, ordering and send queue    -> Session
/// What is left here is the glue: the handshake (handshake.cpp), the
/// requests answered on the io thread, the link rules (link_rules.cpp), and
/// the control loop's replies and telemetry going out.
class Server final : public SessionHost {
 public:
  /// Serves on `io` (call listen() then start()).
  Server(asio::io_context& io, const Config& config, Blackboard& board, common::Clock& clock, ServerInfo info);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds [server] listen_host:listen_port. Errors name the address.
  [[nodiscard]] common::Result<void> listen();
  /// The bound port (after listen()).
  [[nodiscard]] std::uint16_t port() const;
  /// Starts accepting and listening to the control loop.
  void start();
  /// Wakes the io thread (called by the control thread; never blocks).
  void wake() noexcept;
  /// Stops accepting, tells every client `shutdown`, closes them once their
  /// queues are flushed (at most 1 s), then calls done (io thread).
  void shutdown(std::string reason, std::function<void()> done);
  /// The status object's "store" member (obms/recording.hpp); unset = no database. Before start().
  void set_store_status(std::function<StoreStatus()> f) { store_status_ = std::move(f); }
  /// status.loop (the control loop's timekeeping, PROTOCOL.md section 7); null when unset.
  void set_loop_status(std::function<proto::Json()> f) { loop_status_ = std::move(f); }
  /// Every tick's telemetry and every broadcast event are also handed to
  /// the watchers (the Foxglove bridge, the MQTT publisher) through this
  /// feed, which posts copies to their own thread and never waits (it
  /// outlives the server's use of it). Before start().
  void set_watchers(WatcherFeed* feed) { watchers_ = feed; }
  /// The fleet broker's publisher, for status.mqtt (thread-safe). Before start().
  void set_mqtt(MqttPublisher* mqtt) { mqtt_ = mqtt; }
  /// The mode names welcome announces (before start()).
  void set_modes(const ModeRegistry& modes);
  /// Makes the ROS 2 /cmd_vel source an operator called `name` (before
  /// start()): it gets a client id of its own, which status and the lease
  /// events show while it holds the lease.
  void enable_ros2_operator(std::string name);
  /// Reserves the client id the web monitor's e-stop is sent as (a monitor
  /// that does not hold the lease); its refusals are logged. Before start().
  [[nodiscard]] std::uint64_t enable_web_estop();
  /// One /cmd_vel twist [m/s, rad/s] (io thread: the DDS thread posts it
  /// here). Under the rules of a TCP control client's drive: it takes the
  /// lease only when nobody holds it, or with [ros2] allow_takeover with
  /// the first twist of a stream (after silence longer than deadman_s);
  /// then the mode, the neutral-first rule, the deadman and the limits apply.
  /// There is nobody to answer on DDS: a refusal is logged (rate-limited).
  void on_ros2_twist(double linear_m_s, double angular_rad_s);
  /// Twists refused so far (lease held, wrong mode, neutral first).
  [[nodiscard]] std::uint64_t ros2_refused() const noexcept { return ros2_.refused; }
  /// Connected sessions (io thread).
  [[nodiscard]] std::size_t session_count() const noexcept { return sessions_.size(); }

  // SessionHost
  void on_message(const std::shared_ptr<Session>& s, proto::Message m) override;
  void on_closed(std::uint64_t id) override;
  [[nodiscard]] bool stopping() const override { return shutting_down_; }
  [[nodiscard]] common::Duration link_now() const override { return link_clock_.now(); }

 private:
  void accept();
  /// accept() failed with `ec`: free a descriptor or back off, then accept again.
  void accept_failed(const boost::system::error_code& ec);
  /// A connection waits in the listen backlog (poll, no wait).
  [[nodiscard]] bool backlog_waiting();
  void read_wake();
  void on_wake();
  void handle_hello(const std::shared_ptr<Session>& s, const proto::Message& m);
  void handle_auth(const std::shared_ptr<Session>& s, const proto::Message& m);
  void grant(const std::shared_ptr<Session>& s);
  void handle_request(const std::shared_ptr<Session>& s, const proto::Message& m);
  // The requests the io thread answers (the request table's Answerer io).
  void answer(Session& s, const proto::Message& m, const PingRequest& r);
  void answer(Session& s, const proto::Message& m, const StatusRequest& r);
  void answer(Session& s, const proto::Message& m, const SubscribeRequest& r);
  void answer(Session& s, const proto::Message& m, const DriveRequest& r);
  void answer(Session& s, const proto::Message& m, const ReleaseRequest& r);
  void answer(Session& s, const proto::Message& m, const StepRequest& r);
  /// Learns the link's delay from a ping's or drive's `sent_ms`; false (the
  /// error is sent) when the drive is late (obms/net/link_rules.cpp).
  [[nodiscard]] bool accept_transit(Session& s, const proto::Message& m, std::optional<double> sent_ms);
  /// (Re)arms the timer that takes the lease from a silent holder, or stops
  /// it when nobody holds the lease (obms/net/link_rules.cpp).
  void watch_holder();
  /// The timer fired for `watched`: releases its lease if it is still silent.
  void check_holder(std::uint64_t watched);
  /// Carries out a change the LeaseKeeper decided: the blackboard, the
  /// previous holder told and demoted, every client told, the silence timer.
  void apply(const LeaseChange& change);
  void broadcast(const proto::Json& message);
  /// A /cmd_vel twist was not applied: logged, at most every few seconds.
  void refuse_ros2(const std::string& why);
  [[nodiscard]] proto::Json status_object() const;
  [[nodiscard]] proto::Json welcome_object(const Session& s) const;
  /// The lease holder as the wire shows it (none when nobody holds it).
  [[nodiscard]] std::optional<proto::OperatorInfo> holder_info() const;
  [[nodiscard]] const std::string& token_for(proto::Role role) const;
  /// The handshake timeout for a new connection: shorter while many are unfinished.
  [[nodiscard]] std::chrono::steady_clock::duration handshake_timeout() const;

  asio::io_context& io_;
  const Config& config_;
  Blackboard& board_;
  common::Clock& clock_;
  // Real time for what happens on the links (transit delay, silence), even
  // when the control clock is simulated: a network delays in real time.
  common::SteadyClock link_clock_;
  ServerInfo info_;
  ReplyContext reply_context_;  ///< what the reply encoder needs of the config (obms/net/reply_encoder.hpp)
  asio::ip::tcp::acceptor acceptor_;
  int wake_fd_ = -1;
  asio::posix::stream_descriptor wake_;
  std::uint64_t wake_buffer_ = 0;
  SessionManager sessions_;
  LeaseKeeper lease_;
  RequestRouter router_;
  Snapshot snap_;
  std::uint64_t last_tick_ = 0;
  std::uint64_t last_mode_changes_ = 0;
  std::uint64_t last_power_changes_ = 0;  // PowerStatus::level_changes last seen (battery events)
  std::uint64_t last_faults_ = 0;
  std::uint64_t last_deadman_trips_ = 0;
  bool shutting_down_ = false;
  std::function<void()> shutdown_done_;
  std::function<StoreStatus()> store_status_;
  std::function<proto::Json()> loop_status_;
  std::unique_ptr<asio::steady_timer> shutdown_timer_;
  WatcherFeed* watchers_ = nullptr;
  MqttPublisher* mqtt_ = nullptr;
  asio::steady_timer holder_timer_{io_};  ///< due when the lease holder becomes silent
  asio::steady_timer accept_timer_{io_};  ///< backing off after accept errors
  std::chrono::milliseconds accept_backoff_{0};
  std::uint64_t accept_errors_ = 0;         ///< accept() failures (logged rate-limited)
  std::uint64_t accept_errors_logged_ = 0;
  std::chrono::steady_clock::time_point accept_error_logged_at_{};
  /// The ROS 2 /cmd_vel operator (id 0: [ros2] cmd_vel is off).
  struct Ros2Operator {
    std::uint64_t id = 0;
    std::string name;
    common::Duration heard_at{};  ///< link clock: the last twist
    bool heard = false;           ///< a twist has come (heard_at means something)
    /// The current twist stream (twists no more than deadman_s apart) has
    /// not yet reached the lease: its first twist may take the lease over
    /// ([ros2] allow_takeover), no later one (the lease keeper's one
    /// takeover per hello, for a source without a hello).
    bool may_take_over = false;
    std::uint64_t seq = 0;        ///< drive seq of its twists
    std::uint64_t refused = 0;
    std::uint64_t refused_logged = 0;
    std::chrono::steady_clock::time_point refusal_logged_at{};
  };
  Ros2Operator ros2_;
  std::uint64_t web_estop_id_ = 0;  ///< the web monitor's e-stop (0: not offered)
  /// Held open so that, out of descriptors, one can be freed to accept and
  /// close a connection instead of leaving it in the backlog (EMFILE).
  int reserve_fd_ = -1;
};

}  // namespace obms
