#pragma once
// One client connection (io thread only). Sessions follow Asio's
// chat_server: each is enable_shared_from_this, with one write in flight and
// a bounded queue behind it, in which a slow client loses its oldest
// telemetry (never replies, errors or events). Reading is back-pressured:
// while [server] max_requests_in_flight of the client's lines are pending
// (requests the control loop has not answered, replies and events unsent),
// the session reads no further requests, so a client that pipelines many
// gets every reply, and only events can push a client that never reads over
// send_queue_hard_max (PROTOCOL.md section 2).

#include <array>
#include <deque>
#include <memory>
#include <optional>
#include <string>

#include "obms/control/transit_delay.hpp"
#include "obms/net/server.hpp"
#include "proto/codec.hpp"

namespace obms {

using tcp = asio::ip::tcp;

/// One client connection (io thread only).
class Session : public std::enable_shared_from_this<Session> {
 public:
  enum class Phase : std::uint8_t { hello, auth, ready, closing };

  Session(Server& server, tcp::socket socket, std::uint64_t id)
      : server_(server),
        socket_(std::move(socket)),
        timer_(socket_.get_executor()),
        inbox_(server.config_.server.max_line_bytes),
        id_(id) {}

  /// Socket options, the handshake timer, and the first read.
  void start();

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
  /// Closes at once; the server forgets the session on its next turn.
  void close_now();

  /// A request was handed to the control loop: pending until loop_answered().
  void loop_posted() noexcept { ++loop_pending_; }
  /// The control loop answered one of this client's requests (its reply,
  /// if any, is sent separately).
  void loop_answered();

  /// Longest a closing session waits for its queue to flush and for the
  /// client's EOF (real time).
  static constexpr std::chrono::seconds kCloseLinger{5};

  Server& server_;
  tcp::socket socket_;
  asio::steady_timer timer_;
  proto::LineBuffer inbox_;
  std::uint64_t id_;
  std::string peer_;
  Phase phase_ = Phase::hello;
  proto::Role role_ = proto::Role::monitor;
  std::string name_;
  bool takeover_ = false;
  std::string nonce_;
  double rate_hz_ = 0.0;
  double last_sent_t_ = -1e300;
  std::uint64_t dropped_ = 0;
  common::Duration heard_at_{0};  ///< [ns] link clock when bytes from this client last arrived
  TransitDelay transit_;          ///< learns this client's clock offset from sent_ms

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> data;
    bool droppable;
  };

  void read();
  /// Handles the buffered complete lines while the client has fewer than
  /// max_requests_in_flight pending, then reads on (or pauses).
  void process_input();
  /// Reading paused and the client is below the limit again: go on.
  void resume_if_paused();
  void write_next();
  /// The queue is flushed after close_after_flush(): FIN, then drain.
  void finish_close();
  /// More than send_queue_hard_max replies and events unsent: the queue is
  /// replaced by one send_queue_overflow line and the session closes.
  void overflow();
  [[nodiscard]] std::size_t in_flight() const noexcept { return pending_important_ + loop_pending_; }

  std::array<char, 16384> buf_{};
  std::deque<Outgoing> queue_;
  bool writing_ = false;
  bool closed_ = false;
  bool read_pending_ = false;   // an async read is outstanding
  bool paused_ = false;         // back-pressure: lines wait in inbox_, no read is issued
  bool draining_ = false;       // closing: input is read and discarded until EOF
  std::size_t pending_important_ = 0;  // replies, errors and events queued unsent
  std::size_t loop_pending_ = 0;       // requests the control loop has not answered yet
};

}  // namespace obms
