#pragma once
// One client connection (io thread only). Sessions follow Asio's
// chat_server: each is enable_shared_from_this, with one write in flight and
// a bounded queue behind it (obms/net/fanout.hpp), in which a slow client
// loses its oldest telemetry (never replies, errors or events). Reading is
// back-pressured: while [server] max_requests_in_flight of the client's
// lines are pending (requests the control loop has not answered, replies
// and events unsent), the session reads no further requests, so a client
// that pipelines many gets every reply, and only events can push a client
// that never reads over send_queue_hard_max (PROTOCOL.md section 2).
//
// A client's requests take effect in the order sent (PROTOCOL.md section 2,
// "Order"): while the session is busy() (requests with the control loop,
// its new lease or its step not applied yet), the server hold()s what it
// would answer at once (drive, step, status, a refusal ...), so `set_mode
// teleop` then `drive` is never judged against the old mode, and a `step`
// never overtakes the requests before it.
//
// The session knows nothing of the lease, the robot or the other clients:
// what it reads goes to its SessionHost (the server), which decides.

#include <array>
#include <memory>
#include <optional>
#include <string>

#include "common/clock.hpp"
#include "obms/config.hpp"
#include "obms/control/transit_delay.hpp"
#include "obms/net/fanout.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>

namespace obms {

class Session;

/// What a session needs from the server that owns it (io thread).
class SessionHost {
 public:
  /// A complete, decoded line from `s`.
  virtual void on_message(const std::shared_ptr<Session>& s, proto::Message m) = 0;
  /// `id`'s socket is closed: forget it (called once, deferred).
  virtual void on_closed(std::uint64_t id) = 0;
  /// The daemon is stopping: closing sessions do not linger.
  [[nodiscard]] virtual bool stopping() const = 0;
  /// Real time for the link (transit delay, silence), even under lock-step.
  [[nodiscard]] virtual common::Duration link_now() const = 0;

 protected:
  ~SessionHost() = default;
};

/// One client connection (io thread only).
class Session : public std::enable_shared_from_this<Session> {
 public:
  enum class Phase : std::uint8_t { hello, auth, ready, closing };
  using tcp = boost::asio::ip::tcp;

  Session(SessionHost& host, const ServerConfig& config, tcp::socket socket, std::uint64_t id, double tick_period_s);

  /// Socket options, the handshake timer (`handshake_timeout`, real time),
  /// and the first read.
  void start(std::chrono::steady_clock::duration handshake_timeout);

  /// Queues one line. Telemetry (droppable) beyond the bound loses the
  /// oldest queued telemetry; other lines beyond the hard bound drop the client.
  void send(std::shared_ptr<const std::string> line, bool droppable);
  void send_json(const proto::Json& j) { send(std::make_shared<const std::string>(proto::encode(j)), false); }

  /// Sends an error line and then closes (framing lost, auth failed, ...).
  void fail_and_close(std::optional<std::uint64_t> id, std::string_view code, std::string_view message);
  /// Closes once the queued lines are written: FIN, then what the client
  /// still sends is read and discarded until its EOF, so that unread
  /// requests do not make the kernel reset the connection and destroy the
  /// last lines in transit. Bounded by kCloseLinger.
  void close_after_flush();
  /// Closes at once (the file descriptor is free when this returns); the
  /// server forgets the session on its next turn.
  void close_now();

  /// A request was handed to the control loop: pending until loop_answered().
  void loop_posted() noexcept { ++loop_pending_; }
  /// The control loop answered one of this client's requests (its reply,
  /// if any, is sent separately).
  void loop_answered();

  // --- identity, set by the handshake
  [[nodiscard]] std::uint64_t id() const noexcept { return id_; }
  [[nodiscard]] const std::string& peer() const noexcept { return peer_; }
  /// The peer's address alone (no port): unauthenticated connections are counted per address.
  [[nodiscard]] const std::string& peer_address() const noexcept { return peer_address_; }
  [[nodiscard]] Phase phase() const noexcept { return phase_; }
  /// When the connection was accepted (steady clock).
  [[nodiscard]] std::chrono::steady_clock::time_point connected_at() const noexcept { return connected_at_; }
  [[nodiscard]] bool ready() const noexcept { return phase_ == Phase::ready; }
  /// Not yet welcomed and not closing: counts against the pre-handshake caps.
  [[nodiscard]] bool unauthenticated() const noexcept { return phase_ == Phase::hello || phase_ == Phase::auth; }
  [[nodiscard]] proto::Role role() const noexcept { return role_; }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  [[nodiscard]] bool wants_takeover() const noexcept { return takeover_; }
  /// hello was valid: who the client says it is.
  void identify(proto::Role role, std::string name, bool takeover);
  /// A token is configured for the role: the challenge was sent with `nonce`.
  void challenged(std::string nonce);
  [[nodiscard]] const std::string& nonce() const noexcept { return nonce_; }
  /// welcome is about to be sent: the handshake timer stops.
  void welcomed();
  /// The lease went elsewhere (takeover, release, silence): a monitor from now on.
  void demote() noexcept { role_ = proto::Role::monitor; }
  /// This client got the lease with `epoch`: its io-answered requests wait
  /// until the control thread has applied it (a takeover's operator-lost
  /// rule included), so its first `status` or `drive` never meets the
  /// state from before its lease.
  void await_lease_epoch(std::uint64_t epoch) noexcept { awaited_epoch_ = epoch; }
  /// The control thread has applied lease epochs up to `epoch`.
  void lease_applied(std::uint64_t epoch);
  /// This client lock-steps the loop and released tick `tick` with a step:
  /// what it sends next waits until that tick has run (PROTOCOL.md section
  /// 10: what is sent after a step takes effect from the tick after it).
  void await_tick(std::uint64_t tick) noexcept { awaited_tick_ = tick; }
  /// Tick `tick` is done; `stepping`: this client still lock-steps the loop
  /// (when it no longer does, nothing it waits for is coming).
  void tick_done(std::uint64_t tick, bool stepping);
  /// Whether the same client's earlier requests are still being carried
  /// out (loop requests unanswered, its new lease or its step not applied
  /// yet): a request that would be answered at once must wait (hold()).
  [[nodiscard]] bool busy() const noexcept {
    return loop_pending_ > 0 || awaited_epoch_ != 0 || awaited_tick_ != 0;
  }
  /// Keeps `m` to be handled again once busy() is false; reading pauses.
  void hold(proto::Message m);

  // --- telemetry
  /// subscribe: telemetry at `rate_hz` from the next tick on.
  void subscribe(double rate_hz) noexcept { telemetry_.set_rate(rate_hz); }
  [[nodiscard]] double rate_hz() const noexcept { return telemetry_.rate_hz(); }
  /// Whether the tick at `t_s` goes to this client (`every_tick`: it lock-steps the loop).
  [[nodiscard]] bool telemetry_due(double t_s, bool every_tick) noexcept;
  /// Telemetry lines this client lost to its queue bound.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return queue_.dropped(); }

  // --- the link
  /// [link clock] when bytes from this client last arrived.
  [[nodiscard]] common::Duration heard_at() const noexcept { return heard_at_; }
  /// Bytes that arrived but are not read yet count as heard (a busy io
  /// thread, or a paused session, must not cost an operator the lease).
  void hear_unread_bytes();
  /// Learns this client's clock offset from the `sent_ms` stamps.
  [[nodiscard]] TransitDelay& transit() noexcept { return transit_; }

  /// Longest a closing session waits for its queue to flush and for the
  /// client's EOF (real time).
  static constexpr std::chrono::seconds kCloseLinger{5};

 private:
  void read();
  /// Handles the buffered complete lines while the client has fewer than
  /// max_requests_in_flight pending, then reads on (or pauses).
  void process_input();
  /// Reading paused and the client is below the limit again: go on.
  void resume_if_paused();
  /// Whether processing must pause: too many in flight, or an io request
  /// waiting for the client's loop requests.
  [[nodiscard]] bool must_pause() const noexcept;
  void write_next();
  /// The queue is flushed after close_after_flush(): FIN, then drain.
  void finish_close();
  /// More than send_queue_hard_max replies and events unsent: the queue is
  /// replaced by one send_queue_overflow line and the session closes.
  void overflow();
  [[nodiscard]] std::size_t in_flight() const noexcept { return queue_.kept() + loop_pending_; }

  SessionHost& host_;
  const ServerConfig& config_;
  tcp::socket socket_;
  boost::asio::steady_timer timer_;
  proto::LineBuffer inbox_;
  std::uint64_t id_;
  std::string peer_;
  std::string peer_address_;
  Phase phase_ = Phase::hello;
  std::chrono::steady_clock::time_point connected_at_ = std::chrono::steady_clock::now();
  proto::Role role_ = proto::Role::monitor;
  std::string name_;
  bool takeover_ = false;
  std::string nonce_;
  RateDecimator telemetry_;
  common::Duration heard_at_{0};
  TransitDelay transit_;

  std::array<char, 16384> buf_{};
  DropOldestQueue<std::shared_ptr<const std::string>> queue_;
  std::optional<proto::Message> waiting_;  // an io request waiting for the loop's answers (ordering)
  bool writing_ = false;
  bool closed_ = false;
  bool read_pending_ = false;   // an async read is outstanding
  bool paused_ = false;         // lines wait in inbox_, no read is issued
  bool draining_ = false;       // closing: input is read and discarded until EOF
  std::size_t loop_pending_ = 0;  // requests the control loop has not answered yet
  std::uint64_t awaited_epoch_ = 0;  // the lease epoch this client waits to see applied, 0 = none
  std::uint64_t awaited_tick_ = 0;   // the tick this client's step released, until it has run; 0 = none
  std::size_t unread_bytes_seen_ = 0;  // what hear_unread_bytes() found waiting last time

};

}  // namespace obms
