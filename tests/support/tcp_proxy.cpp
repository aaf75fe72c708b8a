// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "tests/support/tcp_proxy.hpp"

#include <array>
#include <deque>
#include <stdexcept>
#include <string>
#include <vector>

#include <boost/asio.hpp>

namespace obms_test {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using SteadyTime = std::chrono::steady_clock::time_point;

// Named, not anonymous: TcpProxy::Impl (external linkage) holds these types,
// which a unity build (CI's sanitizer trees) would flag as subobject-linkage.
namespace proxy_detail {

// One direction of one connection: reads `from`, holds each chunk until it
// is due, writes it to `to`. One write in flight; chunks stay in order.
class Direction : public std::enable_shared_from_this<Direction> {
 public:
  Direction(tcp::socket& from, tcp::socket& to, const std::atomic<std::int64_t>& delay_ms,
            const std::atomic<bool>& black_hole)
      : from_(from), to_(to), timer_(from.get_executor()), delay_ms_(delay_ms), black_hole_(black_hole) {}

  void start() { read(); }

 private:
  struct Chunk {
    SteadyTime due;
    std::string bytes;
  };

  void read() {
    from_.async_read_some(asio::buffer(buf_), [self = shared_from_this()](const boost::system::error_code& ec,
                                                                          std::size_t n) {
      if (ec) return self->close();
      if (!self->black_hole_.load()) {
        SteadyTime due = std::chrono::steady_clock::now() + std::chrono::milliseconds(self->delay_ms_.load());
        // A shorter delay set later must not overtake bytes already held.
        if (!self->held_.empty() && due < self->held_.back().due) due = self->held_.back().due;
        self->held_.push_back(Chunk{due, std::string(self->buf_.data(), n)});
        if (!self->writing_) self->write_next();
      }
      self->read();
    });
  }

  void write_next() {
    if (black_hole_.load()) held_.clear();
    if (held_.empty()) {
      writing_ = false;
      return;
    }
    writing_ = true;
    timer_.expires_at(held_.front().due);
    timer_.async_wait([self = shared_from_this()](const boost::system::error_code& ec) {
      if (ec) return;
      if (self->black_hole_.load()) return self->write_next();  // dropped
      asio::async_write(self->to_, asio::buffer(self->held_.front().bytes),
                        [self](const boost::system::error_code& e, std::size_t) {
                          if (e) return self->close();
                          self->held_.pop_front();
                          self->write_next();
                        });
    });
  }

  void close() {
    boost::system::error_code ignored;
    from_.close(ignored);
    to_.close(ignored);
    timer_.cancel();
  }

  tcp::socket& from_;
  tcp::socket& to_;
  asio::steady_timer timer_;
  const std::atomic<std::int64_t>& delay_ms_;
  const std::atomic<bool>& black_hole_;
  std::array<char, 16384> buf_{};
  std::deque<Chunk> held_;
  bool writing_ = false;
};

// Both sockets of one proxied connection; the directions keep it alive.
struct Pipe {
  explicit Pipe(asio::io_context& io) : client(io), server(io) {}
  tcp::socket client;
  tcp::socket server;
};

}  // namespace proxy_detail

using proxy_detail::Direction;
using proxy_detail::Pipe;

struct TcpProxy::Impl {
  explicit Impl(std::uint16_t target) : acceptor(io, tcp::endpoint(asio::ip::address_v4::loopback(), 0)), target_port(target) {}

  void accept(const std::atomic<std::int64_t>& delay_ms, const std::atomic<bool>& black_hole) {
    auto pipe = std::make_shared<Pipe>(io);
    acceptor.async_accept(pipe->client, [this, pipe, &delay_ms, &black_hole](const boost::system::error_code& ec) {
      if (ec) return;
      boost::system::error_code e;
      pipe->server.connect(tcp::endpoint(asio::ip::address_v4::loopback(), target_port), e);
      if (e) {
        pipe->client.close(e);
      } else {
        pipe->client.set_option(tcp::no_delay(true), e);
        pipe->server.set_option(tcp::no_delay(true), e);
        pipes.push_back(pipe);  // the sockets outlive both directions' handlers
        std::make_shared<Direction>(pipe->client, pipe->server, delay_ms, black_hole)->start();
        std::make_shared<Direction>(pipe->server, pipe->client, delay_ms, black_hole)->start();
      }
      accept(delay_ms, black_hole);
    });
  }

  asio::io_context io;
  tcp::acceptor acceptor;
  std::uint16_t target_port;
  std::vector<std::shared_ptr<Pipe>> pipes;
};

TcpProxy::TcpProxy(std::uint16_t target_port) : impl_(std::make_unique<Impl>(target_port)) {
  port_ = impl_->acceptor.local_endpoint().port();
  impl_->accept(delay_ms_, black_hole_);
  thread_ = std::thread([this] { impl_->io.run(); });
}

TcpProxy::~TcpProxy() {
  impl_->io.stop();
  thread_.join();
}

}  // namespace obms_test
