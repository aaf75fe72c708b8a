#pragma once
// One board on one serial line: opens the device, checks the board's HELLO
// reply (kind and protocol version), then a reader thread decodes frames and
// hands them to the driver. When the line drops (hang-up, read error, device
// gone) the thread re-opens the device path with exponential backoff and
// handshakes again. send() is safe from the control thread: it never blocks
// (non-blocking fd; a full buffer drops the frame) and never allocates.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "common/clock.hpp"
#include "common/result.hpp"
#include "hal/serial/frame.hpp"
#include "hal/serial/messages.hpp"
#include "hal/serial/serial_port.hpp"

namespace hal::serial {

/// Steady-clock time as a Duration since the steady clock's own epoch [ns];
/// link freshness is judged on it, whatever clock the control loop uses.
[[nodiscard]] common::Duration steady_now() noexcept;

struct LinkConfig {
  std::string name = "board";           ///< "mcm" / "scm", for errors and logs
  std::string device;                   ///< device path, for errors
  BoardKind kind = BoardKind::mcm;      ///< the board that must answer
  std::chrono::milliseconds hello_timeout{500};   ///< configure() waits this long for HELLO_REPLY
  std::chrono::milliseconds hello_resend{100};    ///< HELLO is repeated at this interval
  std::chrono::milliseconds backoff_min{50};      ///< first re-open delay after the line drops
  std::chrono::milliseconds backoff_max{1000};    ///< re-open delay cap
};

/// Counters a test or a status page may show.
struct LinkStats {
  std::uint32_t bad_frames = 0;   ///< frames dropped by the decoder (CRC, length)
  std::uint32_t good_frames = 0;  ///< frames delivered
  std::uint32_t reconnects = 0;   ///< successful re-opens after a drop
  std::uint32_t drops = 0;        ///< times the line was lost
  std::uint32_t tx_dropped = 0;   ///< frames not written (line down or buffer full)
};

class BoardLink {
 public:
  /// Opens the line; tests pass an opener returning one end of a socketpair.
  using Opener = std::function<common::Result<Fd>()>;
  /// Called on the reader thread for every good frame after the handshake.
  using FrameSink = std::function<void(const Frame&, common::Duration steady_t)>;
  /// Called on the reader thread when a (re)handshake succeeded.
  using UpSink = std::function<void()>;

  BoardLink(LinkConfig config, Opener opener, FrameSink on_frame, UpSink on_up);
  /// A board on a serial device: `opener` (tests), or when empty the device
  /// opened at `baud`; the link config names the board for errors and logs.
  static std::unique_ptr<BoardLink> on_serial(std::string name, BoardKind kind, const std::string& device, int baud,
                                              std::chrono::milliseconds hello_timeout, Opener opener,
                                              FrameSink on_frame, UpSink on_up);
  ~BoardLink();
  BoardLink(const BoardLink&) = delete;
  BoardLink& operator=(const BoardLink&) = delete;
  BoardLink(BoardLink&&) = delete;
  BoardLink& operator=(BoardLink&&) = delete;

  /// Opens the device, handshakes synchronously, starts the reader thread.
  /// Errors: the opener's ("no_device", ...), "no_reply" (nothing answered),
  /// "wrong_board" (the other board's kind), "protocol_version".
  common::Result<HelloReply> start();
  /// Stops the reader thread and closes the line.
  void stop() noexcept;

  /// Sends one frame (seq assigned here). False when the line is down or full.
  bool send(Frame frame) noexcept;
  /// True while the line is open and the board has answered HELLO.
  [[nodiscard]] bool up() const noexcept { return up_.load(); }
  /// steady_now() of the last good frame, 0 before any.
  [[nodiscard]] common::Duration last_rx() const noexcept { return common::Duration(last_rx_ns_.load()); }
  [[nodiscard]] LinkStats stats() const noexcept;
  [[nodiscard]] const LinkConfig& config() const noexcept { return config_; }

 private:
  /// Checks a HELLO_REPLY; fills `error` when the board is the wrong one.
  bool accept_hello(const Frame& f, common::Error& error, HelloReply& reply) const;
  void run() noexcept;
  void drop_line() noexcept;
  bool write_bytes(int fd, std::span<const std::uint8_t> bytes) noexcept;

  LinkConfig config_;
  Opener opener_;
  FrameSink on_frame_;
  UpSink on_up_;

  mutable std::mutex fd_mutex_;  // guards fd_ swaps against send()
  Fd fd_;
  Decoder decoder_;  // reader thread only (and start() before the thread)
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> up_{false};
  std::atomic<std::int64_t> last_rx_ns_{0};
  std::atomic<std::uint8_t> seq_{0};
  std::atomic<std::uint32_t> bad_frames_{0};
  std::atomic<std::uint32_t> good_frames_{0};
  std::atomic<std::uint32_t> reconnects_{0};
  std::atomic<std::uint32_t> drops_{0};
  std::atomic<std::uint32_t> tx_dropped_{0};
};

}  // namespace hal::serial
