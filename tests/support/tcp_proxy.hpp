#pragma once
// obms_test::TcpProxy: a TCP proxy on loopback between a client and a
// server, for tests of what a bad link does (issue 15). Real sockets,
// Boost.Asio, its own io thread. By default it forwards bytes as they come;
//   set_delay(400ms): bytes read from then on are written 0.4 s after they
//                     were read, in both directions, in order (a congested link);
//   black_hole(true): nothing is forwarded any more, in either direction, and
//                     both sockets stay open (a link that died without a FIN).
//
//   obms_test::TcpProxy proxy(daemon.port());
//   options.port = proxy.port();   // the client connects to the proxy
//
// Header and tcp_proxy.cpp; link obms_test_tcp_proxy.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <thread>

namespace obms_test {

class TcpProxy {
 public:
  /// Listens on 127.0.0.1 (ephemeral port) and forwards each connection to
  /// 127.0.0.1:target_port.
  explicit TcpProxy(std::uint16_t target_port);
  ~TcpProxy();
  TcpProxy(const TcpProxy&) = delete;
  TcpProxy& operator=(const TcpProxy&) = delete;

  /// The port clients connect to.
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  /// Bytes read from now on are held this long before they are written.
  void set_delay(std::chrono::milliseconds delay) noexcept { delay_ms_.store(delay.count()); }
  /// On: drop everything read (and everything still held) from now on;
  /// the sockets stay open. Off: forward again (what was dropped is gone).
  void black_hole(bool on) noexcept { black_hole_.store(on); }

  struct Impl;

 private:
  std::atomic<std::int64_t> delay_ms_{0};
  std::atomic<bool> black_hole_{false};
  std::unique_ptr<Impl> impl_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

}  // namespace obms_test
