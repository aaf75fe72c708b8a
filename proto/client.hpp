#pragma once
// The C++ client library of the obms protocol (PROTOCOL.md): used by rcss,
// tools and tests. Synchronous API: connect() does the TCP connect and the
// hello/challenge/auth/welcome handshake; request() sends a request with a
// fresh id and waits for its reply. A reader thread owned by the Client
// receives everything else: telemetry goes to a bounded queue (oldest lost
// first) or to a callback, events to a queue.
//
// Knows nothing of obms internals: only what PROTOCOL.md says.

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "common/result.hpp"
#include "common/unique_fd.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"

namespace proto {

/// How to reach and greet the daemon.
struct ClientOptions {
  std::string host = "127.0.0.1";  ///< daemon address (name or IP)
  std::uint16_t port = 7411;       ///< daemon TCP port
  Role role = Role::monitor;       ///< role asked for in hello
  std::string name = "client";     ///< shown to others (1..64 bytes)
  std::string token;               ///< the role's token; empty when the daemon needs none
  bool takeover = false;           ///< control: take the lease from its holder
  std::chrono::milliseconds timeout{5000};  ///< connect, handshake and default request timeout
  std::size_t telemetry_queue_max = 4096;   ///< queued telemetry kept; oldest lost beyond
  std::size_t max_line_bytes = kDefaultMaxLineBytes;  ///< longest line accepted from the server
  /// A `ping` (no id, stamped) goes out when nothing was sent for this long,
  /// so that obms knows the link is alive (PROTOCOL.md section 4,
  /// "Liveness"); at most a third of welcome.holder_silence_timeout_s. 0 = none.
  std::chrono::milliseconds heartbeat{1000};
};

/// The teaching perturbation fields of `set_learning` (PROTOCOL.md section
/// 7): an unset field is not sent (the daemon keeps its value). Sending any
/// of them restarts the perturbation's RNG from perturb_seed.
struct TeachingSettings {
  std::optional<double> perturb_turn;         ///< sigma, fraction of the max wheel speed, [0, 0.5]; 0 = off
  std::optional<double> perturb_tau_s;        ///< [s] time constant, (0, 3600]
  std::optional<double> perturb_max;          ///< bound on |d|, fraction, [0, 0.5]
  bool perturb_max_default = false;           ///< send perturb_max null: back to 2.5 x perturb_turn (at most 0.5)
  std::optional<std::uint64_t> perturb_seed;  ///< RNG seed, 0 .. 2^53-1
};

/// One connection to obms. Not copyable or movable (it owns a thread).
/// Thread-safe: any thread may call any member.
class Client {
 public:
  /// Connects and completes the handshake. Errors: connect_failed, timeout,
  /// not_obms (the peer sent something other than the protocol, or closed
  /// before welcome; the message names HOST:PORT and what it did), or the
  /// server's error (auth_failed, lease_held, bad_version, ...).
  static common::Result<std::unique_ptr<Client>> connect(ClientOptions options);

  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;
  Client(Client&&) = delete;
  Client& operator=(Client&&) = delete;

  /// The server's welcome.
  [[nodiscard]] const Welcome& welcome() const noexcept { return welcome_; }

  /// Sends `{"type":type, "id":<fresh>, ...fields}` and waits for the reply:
  /// its result, or the server's error (code and message as sent), or
  /// timeout / disconnected.
  common::Result<Json> request(std::string_view type, Json fields = Json::object());
  /// Same with an explicit timeout.
  common::Result<Json> request(std::string_view type, Json fields, std::chrono::milliseconds timeout);
  /// Sends a request without id (no reply on success; an error arrives as an
  /// Event named "error").
  common::Result<void> send(std::string_view type, Json fields = Json::object());
  /// Sends one raw line as is (tests of malformed input); a "\n" is appended.
  common::Result<void> send_raw(std::string_view line);

  /// Sends `drive` {seq, left, right} [rad/s] without id, stamped with
  /// sent_ms (obms refuses it as late_command if the link held it too long);
  /// returns the seq used.
  common::Result<std::uint64_t> drive(double left_rad_s, double right_rad_s);
  /// Sends `drive` {seq, linear_m_s, angular_rad_s, sent_ms} without id.
  common::Result<std::uint64_t> drive_velocity(double linear_m_s, double angular_rad_s);
  /// Next seq drive() will use (seq numbers start at 1 and increase by one).
  [[nodiscard]] std::uint64_t next_seq() const noexcept;
  /// Lock-step acknowledgement of tick `tick` (no id).
  common::Result<void> step(std::uint64_t tick);
  /// Round trip of a `ping` request (stamped with sent_ms) [s].
  common::Result<double> ping();
  /// Asks for telemetry at rate_hz (0 stops); returns the effective rate.
  common::Result<double> subscribe(double rate_hz);
  /// set_mode; returns the result object.
  common::Result<Json> set_mode(std::string_view mode);
  /// set_learning.
  common::Result<Json> set_learning(bool on);
  /// set_learning with teaching perturbation fields; the result has
  /// "learning" and the "teaching" object.
  common::Result<Json> set_learning(bool on, const TeachingSettings& teaching);

  /// Next queued telemetry, waiting up to timeout.
  std::optional<Telemetry> next_telemetry(std::chrono::milliseconds timeout);
  /// Waits for telemetry of a tick > after_tick, discarding older ones.
  std::optional<Telemetry> telemetry_after(std::uint64_t after_tick, std::chrono::milliseconds timeout);
  /// Drops every queued telemetry message.
  void clear_telemetry();
  /// Telemetry lost because the local queue was full.
  [[nodiscard]] std::uint64_t telemetry_lost_locally() const;
  /// Telemetry lines that could not be decoded (telemetry_from_json failed):
  /// not delivered. Non-zero means this library and the server disagree.
  [[nodiscard]] std::uint64_t telemetry_rejected() const;
  /// Why the last rejected telemetry line failed to decode (names the field).
  [[nodiscard]] std::optional<common::Error> last_telemetry_error() const;
  /// Delivers telemetry to `callback` (on the reader thread) instead of the
  /// queue; pass nullptr to go back to the queue.
  void on_telemetry(std::function<void(const Telemetry&)> callback);

  /// The place (Event::seq numbering) of the latest reply a request() got.
  /// Events with a smaller seq were sent before that reply: a mode event
  /// older than the reply to `set_mode` describes the state before it.
  [[nodiscard]] std::uint64_t last_reply_seq() const;
  /// Next event (server events, and errors without id as name "error").
  /// Decode its body with event_from_json or error_reply_from_json.
  std::optional<Event> next_event(std::chrono::milliseconds timeout);
  /// Waits for the event called `name`, discarding others.
  std::optional<Event> wait_event(std::string_view name, std::chrono::milliseconds timeout);

  /// False once the connection is gone.
  [[nodiscard]] bool connected() const;
  /// Why the connection ended (the server's last error, or disconnected).
  [[nodiscard]] std::optional<common::Error> disconnect_reason() const;
  /// Closes the connection and stops the reader thread (idempotent).
  void close();

 private:
  explicit Client(ClientOptions options);
  common::Result<void> open();
  common::Result<void> handshake();
  common::Result<void> exchange_hello();  ///< handshake() without the not_obms translation
  common::Result<Json> read_handshake_line(std::chrono::steady_clock::time_point deadline);
  common::Result<void> write_line(const std::string& line);
  /// Sends all of `line`; the caller holds write_mutex_.
  common::Result<void> send_locked(const std::string& line);
  void reader_loop();
  void dispatch(Message message);
  void mark_disconnected(common::Error why);
  /// Sends the heartbeat ping whenever nothing was written for `every`.
  void heartbeat_loop(std::chrono::milliseconds every);
  /// The `sent_ms` stamp of a drive or ping: [ms] on the steady clock since
  /// this Client was made (PROTOCOL.md section 6, "Late commands").
  [[nodiscard]] std::uint64_t sent_ms() const noexcept;

  ClientOptions options_;
  const std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();
  common::UniqueFd fd_;
  LineBuffer inbox_;
  Welcome welcome_;

  mutable std::mutex write_mutex_;
  std::uint64_t next_seq_ = 1;  // guarded by write_mutex_

  mutable std::mutex mutex_;  // everything below
  std::condition_variable cv_;
  std::uint64_t next_id_ = 1;
  std::map<std::uint64_t, std::optional<Json>> pending_;
  std::deque<Telemetry> telemetry_;
  std::uint64_t telemetry_lost_ = 0;
  std::uint64_t telemetry_rejected_ = 0;
  std::optional<common::Error> last_telemetry_error_;
  std::function<void(const Telemetry&)> telemetry_callback_;
  std::deque<Event> events_;
  std::uint64_t lines_seen_ = 0;     // replies, errors and events read, in order
  std::uint64_t last_reply_seq_ = 0; // lines_seen_ when the latest reply to request() arrived
  bool connected_ = false;
  std::optional<common::Error> disconnect_reason_;
  std::thread reader_;
  bool stopping_ = false;  // close() was called: the heartbeat ends
  std::atomic<std::uint64_t> last_write_ms_{0};  // sent_ms() of the last complete write
  std::thread heartbeat_;
};

}  // namespace proto
