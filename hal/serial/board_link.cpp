#include "hal/serial/board_link.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>

namespace hal::serial {

common::Duration steady_now() noexcept {
  return std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now().time_since_epoch());
}

namespace {
const char* kind_name(BoardKind k) { return k == BoardKind::mcm ? "MCM (motor board)" : "SCM (sensor board)"; }
}  // namespace

std::unique_ptr<BoardLink> BoardLink::on_serial(std::string name, BoardKind kind, const std::string& device,
                                                int baud, std::chrono::milliseconds hello_timeout, Opener opener,
                                                FrameSink on_frame, UpSink on_up) {
  if (!opener) opener = [device, baud] { return open_serial_port(device, baud); };
  LinkConfig lc;
  lc.name = std::move(name);
  lc.device = device;
  lc.kind = kind;
  lc.hello_timeout = hello_timeout;
  return std::make_unique<BoardLink>(std::move(lc), std::move(opener), std::move(on_frame), std::move(on_up));
}

BoardLink::BoardLink(LinkConfig config, Opener opener, FrameSink on_frame, UpSink on_up)
    : config_(std::move(config)), opener_(std::move(opener)), on_frame_(std::move(on_frame)), on_up_(std::move(on_up)) {}

BoardLink::~BoardLink() { stop(); }

LinkStats BoardLink::stats() const noexcept {
  return LinkStats{bad_frames_.load(), good_frames_.load(), reconnects_.load(), drops_.load(), tx_dropped_.load()};
}

bool BoardLink::write_bytes(int fd, std::span<const std::uint8_t> bytes) noexcept {
  std::size_t done = 0;
  // A short write on a non-blocking tty is retried a few times; a frame is
  // never left half-sent on purpose, but a full buffer drops it whole first.
  for (int attempt = 0; attempt < 8 && done < bytes.size(); ++attempt) {
    const long n = write_no_sigpipe(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
      return false;
    } else if (done == 0) {
      return false;
    }
  }
  return done == bytes.size();
}

bool BoardLink::send(Frame frame) noexcept {
  frame.seq = seq_.fetch_add(1);
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const std::size_t n = encode(frame, buf);
  if (n == 0) return false;
  std::lock_guard lock(fd_mutex_);
  if (!fd_.valid() || !write_bytes(fd_.get(), std::span<const std::uint8_t>(buf.data(), n))) {
    tx_dropped_.fetch_add(1);
    return false;
  }
  return true;
}

bool BoardLink::accept_hello(const Frame& f, common::Error& error, HelloReply& reply) const {
  auto r = parse_hello_reply(f);
  if (!r) return false;
  if (r->kind != config_.kind) {
    error = common::fail("wrong_board", config_.name + " on " + config_.device + ": expected the " +
                                            kind_name(config_.kind) + " but the " + kind_name(r->kind) +
                                            " answered (swapped device paths?)");
    return false;
  }
  if (r->protocol_version != kProtocolVersion) {
    error = common::fail("protocol_version", config_.name + " on " + config_.device + ": board speaks protocol version " +
                                                 std::to_string(r->protocol_version) + ", obms speaks " +
                                                 std::to_string(kProtocolVersion) + " (update the firmware or obms)");
    return false;
  }
  reply = *r;
  return true;
}

common::Result<HelloReply> BoardLink::start() {
  stop();
  auto opened = opener_();
  if (!opened) return std::move(opened).error();
  {
    std::lock_guard lock(fd_mutex_);
    fd_ = std::move(opened.value());
  }
  decoder_.reset();
  const int fd = fd_.get();
  const auto deadline = std::chrono::steady_clock::now() + config_.hello_timeout;
  auto next_hello = std::chrono::steady_clock::now();
  common::Error refusal;
  HelloReply reply;
  bool answered = false;
  std::array<std::uint8_t, 256> buf{};
  while (!answered && std::chrono::steady_clock::now() < deadline) {
    if (std::chrono::steady_clock::now() >= next_hello) {
      send(pack(Hello{}));
      next_hello += config_.hello_resend;
    }
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 10) > 0 && (p.revents & POLLIN) != 0) {
      const ssize_t n = ::read(fd, buf.data(), buf.size());
      if (n > 0) {
        decoder_.push(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), [&](const Frame& f) {
          if (!answered && refusal.code.empty()) answered = accept_hello(f, refusal, reply);
        });
      }
    }
    if (!refusal.code.empty()) break;
  }
  if (!answered) {
    stop();
    if (!refusal.code.empty()) return refusal;
    return common::fail("no_reply", config_.name + " on " + config_.device + ": no HELLO_REPLY within " +
                                        std::to_string(config_.hello_timeout.count()) +
                                        " ms (board powered? right device and baud?)");
  }
  last_rx_ns_.store(steady_now().count());
  up_.store(true);
  if (on_up_) on_up_();
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
  return reply;
}

void BoardLink::stop() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  up_.store(false);
  std::lock_guard lock(fd_mutex_);
  fd_.reset();
}

void BoardLink::drop_line() noexcept {
  up_.store(false);
  drops_.fetch_add(1);
  std::lock_guard lock(fd_mutex_);
  fd_.reset();
}

void BoardLink::run() noexcept {
  std::array<std::uint8_t, 256> buf{};
  auto backoff = config_.backoff_min;
  auto next_open = std::chrono::steady_clock::now();
  auto next_hello = std::chrono::steady_clock::now();
  bool handshaking = false;  // after a re-open, until HELLO_REPLY
  while (!stop_.load()) {
    int fd = -1;
    {
      std::lock_guard lock(fd_mutex_);
      fd = fd_.get();
    }
    const auto now = std::chrono::steady_clock::now();
    if (fd < 0) {
      if (now < next_open) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        continue;
      }
      auto opened = opener_();
      if (!opened) {
        next_open = now + backoff;
        backoff = std::min(backoff * 2, config_.backoff_max);
        continue;
      }
      {
        std::lock_guard lock(fd_mutex_);
        fd_ = std::move(opened.value());
        fd = fd_.get();
      }
      decoder_.reset();
      handshaking = true;
      next_hello = now;
    }
    if (handshaking && now >= next_hello) {
      send(pack(Hello{}));
      next_hello = now + config_.hello_resend;
    }
    pollfd p{fd, POLLIN, 0};
    const int pr = ::poll(&p, 1, 20);
    if (pr < 0) {
      if (errno == EINTR) continue;
      drop_line();
      continue;
    }
    if (pr == 0) continue;
    if ((p.revents & POLLIN) != 0) {
      const ssize_t n = ::read(fd, buf.data(), buf.size());
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) continue;
      if (n <= 0) {  // EOF or EIO: the other end hung up
        drop_line();
        next_open = std::chrono::steady_clock::now() + config_.backoff_min;
        backoff = config_.backoff_min;
        continue;
      }
      const auto t = steady_now();
      decoder_.push(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), [&](const Frame& f) {
        if (handshaking) {
          common::Error refusal;
          HelloReply reply;
          if (accept_hello(f, refusal, reply)) {
            handshaking = false;
            reconnects_.fetch_add(1);
            backoff = config_.backoff_min;
            last_rx_ns_.store(t.count());
            up_.store(true);
            if (on_up_) on_up_();
          }
          return;  // nothing else counts before the board said who it is
        }
        if (f.type == static_cast<std::uint8_t>(MsgType::hello_reply)) return;
        good_frames_.fetch_add(1);
        last_rx_ns_.store(t.count());
        on_frame_(f, t);
      });
      const auto& s = decoder_.stats();
      bad_frames_.store(s.bad_crc + s.bad_length);
    } else if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) {
      drop_line();
      next_open = std::chrono::steady_clock::now() + config_.backoff_min;
      backoff = config_.backoff_min;
    }
  }
}

}  // namespace hal::serial
