#pragma once
// The Foxglove WebSocket bridge (proto/FOXGLOVE.md): a monitor-only server of
// the Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1) with
// Boost.Beast, on the watchers' io thread (not the TCP server's), fed once
// per tick through a WatcherFeed. It accepts no command but the e-stop, and
// that only when offered (offer_estop(), loopback only), so it needs no
// token; binding it beyond loopback shows the robot's telemetry to anyone
// who can reach the port.
//
// Threads: every member function runs on the thread of the io_context given
// to the constructor (listen(), port() and start() before that thread runs).
//
// Like a TCP monitor, each client has a bounded queue that loses its oldest
// data messages: a client that never reads disturbs no one. What one client
// can cause is bounded ([foxglove] max_subscriptions, ..._per_op,
// tick_messages_per_client, tick_bytes_per_client), the fan-out of a tick
// stops after tick_budget_ms (the clients left go first on the next tick),
// and a client that answers no ping for idle_timeout_s is closed. A client
// frame that is not a known JSON operation gets a status message; one larger
// than [foxglove] max_message_bytes closes that connection (1009).
//
// An HTTP GET on the port (not an upgrade) is answered with a short text
// page; a request without the subprotocol is refused with 400.

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include <boost/asio.hpp>

#include "common/result.hpp"
#include "obms/config.hpp"
#include "obms/net/fanout.hpp"
#include "obms/net/foxglove_channels.hpp"
#include "proto/messages.hpp"

namespace obms {

class FoxgloveBridge {
 public:
  /// Serves on `io`; `tick_rate_hz` is the control rate ([foxglove] rate_hz 0 = every tick).
  FoxgloveBridge(boost::asio::io_context& io, const FoxgloveConfig& config, foxglove::BridgeFacts facts,
                 double tick_rate_hz);
  ~FoxgloveBridge();
  FoxgloveBridge(const FoxgloveBridge&) = delete;
  FoxgloveBridge& operator=(const FoxgloveBridge&) = delete;

  /// Binds [foxglove] listen. Errors name the address.
  [[nodiscard]] common::Result<void> listen();
  /// The bound port (after listen(); any thread).
  [[nodiscard]] std::uint16_t port() const;
  /// Starts accepting (io thread runs it).
  void start();
  /// Closes the acceptor and every client (going away, 1001); `done` runs
  /// once every client has gone, or after `grace` when some do not answer
  /// (their sockets are then closed outright).
  void stop(std::function<void()> done = nullptr, std::chrono::milliseconds grace = std::chrono::milliseconds(500));

  /// One control tick's telemetry (the bridge's thread).
  void on_tick(const proto::Telemetry& t);
  /// One protocol event, published on /obms/log (the bridge's thread).
  void on_event(const proto::Json& event);

  /// One camera frame (JPEG, taken at control-clock `t_s`), published on
  /// /obms/camera with its calibration on /obms/camera_calibration (the
  /// bridge's thread). Not counted in the per-tick allowance; bounded by
  /// each client's queue like all data.
  void on_camera_frame(double t_s, const std::string& jpeg);
  /// Told how many subscriptions watch /obms/camera whenever that changes
  /// (the bridge's thread): the camera renders only while someone watches.
  void on_camera_demand(std::function<void(std::size_t)> demand) { camera_demand_ = std::move(demand); }

  /// Offers the e-stop (proto/FOXGLOVE.md, "The e-stop"): serverInfo's
  /// metadata says so, and a client's `obms.estop` runs `estop` (on the
  /// bridge's thread). The daemon calls this only for a bridge on loopback.
  void offer_estop(std::function<void()> estop) { estop_ = std::move(estop); }

  /// Clients with a finished WebSocket handshake.
  [[nodiscard]] std::size_t client_count() const noexcept;

  class Client;

 private:
  friend class Client;
  void accept();
  void remove(std::uint64_t id);
  [[nodiscard]] std::size_t upgraded_count() const noexcept;  ///< connections holding a WebSocket slot
  void log_refusal();                                          ///< a refused connection, logged at most every 10 s
  void publish(foxglove::Channel channel, const proto::Json& message, double t_s);
  [[nodiscard]] std::string server_info_text() const;
  [[nodiscard]] std::string advertise_text() const;
  void update_camera_demand();  ///< after a (un)subscription or a client's going

  boost::asio::io_context& io_;
  const FoxgloveConfig& config_;
  foxglove::BridgeFacts facts_;
  std::vector<foxglove::ChannelSpec> channels_;
  double tick_rate_hz_;
  boost::asio::ip::tcp::acceptor acceptor_;
  boost::asio::steady_timer accept_timer_;  ///< the pause after an accept error (EMFILE...)
  std::uint16_t port_ = 0;
  std::uint64_t accept_errors_ = 0;
  std::chrono::steady_clock::time_point last_accept_log_{};
  std::uint64_t refusals_ = 0;
  std::chrono::steady_clock::time_point last_refusal_log_{};
  std::uint64_t fanout_cursor_ = 0;  ///< the last client served by a tick's fan-out
  std::uint64_t budget_exhausted_ = 0;
  std::chrono::steady_clock::time_point last_budget_log_{};
  std::map<std::uint64_t, std::shared_ptr<Client>> clients_;
  std::uint64_t next_id_ = 1;
  std::map<foxglove::Channel, RateDecimator> decimators_;  ///< [foxglove] rate_hz per channel
  double last_world_t_ = -1e9;                       ///< the scene's world entity goes out once a second
  double last_t_s_ = 0.0;                            ///< the latest tick's time (events are stamped with it)
  std::string session_id_;
  bool stopped_ = false;
  std::function<void()> stopped_done_;
  std::unique_ptr<boost::asio::steady_timer> stop_timer_;
  std::function<void(std::size_t)> camera_demand_;
  std::function<void()> estop_;     ///< set: the e-stop is offered
  std::size_t camera_viewers_ = 0;  ///< what camera_demand_ was last told
};

}  // namespace obms
