#pragma once
// A client written against PROTOCOL.md on a plain socket, so that a campaign
// controls exactly what reaches the kernel (RST, FIN, silence, odd hellos):
// shared by deadman-campaign and abuse-campaign.

#include <chrono>
#include <cstdint>
#include <string>

#include "common/result.hpp"
#include "proto/codec.hpp"

namespace campaign {

class RawDriver {
 public:
  RawDriver() = default;
  ~RawDriver();
  RawDriver(const RawDriver&) = delete;
  RawDriver& operator=(const RawDriver&) = delete;

  /// TCP connect to host:port (TCP_NODELAY), giving up after `timeout`.
  common::Result<void> connect(std::uint16_t port, const std::string& host = "127.0.0.1",
                               std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));
  /// Sends `hello` and returns the server's first answer as it came (welcome,
  /// challenge or error), within `timeout`.
  common::Result<proto::Json> hello(const proto::Json& hello,
                                    std::chrono::milliseconds timeout = std::chrono::milliseconds(10000));
  /// connect + hello (control, takeover) + welcome + set_mode teleop.
  common::Result<void> start(std::uint16_t port, const std::string& name);
  /// `drive` {seq, left, right} without id and without sent_ms.
  common::Result<void> drive(double left, double right);
  /// Sends one line ("\n" appended).
  common::Result<void> write_line(std::string line);
  /// The next JSON line from the server within `timeout`. Errors: timeout,
  /// disconnected.
  common::Result<proto::Json> next_line(std::chrono::milliseconds timeout);
  /// SO_LINGER 0 then close: the kernel discards what is queued and sends RST.
  void reset();
  /// An orderly FIN. (close() with unread bytes in the receive queue would
  /// send RST instead, so a campaign half-closes and closes later.)
  void finish();
  /// Closes the socket (idempotent).
  void close();
  [[nodiscard]] std::uint64_t client_id() const noexcept { return client_id_; }

 private:
  int fd_ = -1;
  std::string buffer_;
  std::uint64_t seq_ = 0;
  std::uint64_t client_id_ = 0;
};

}  // namespace campaign
