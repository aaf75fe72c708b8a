// One client connection: the read loop (framing, decoding, handing lines to
// the server in order) and the bounded write queue (obms/net/session.hpp).

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/session.hpp"

#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <spdlog/spdlog.h>

namespace obms {

namespace asio = boost::asio;

Session::Session(SessionHost& host, const ServerConfig& config, tcp::socket socket, std::uint64_t id,
                 double tick_period_s)
    : host_(host),
      config_(config),
      socket_(std::move(socket)),
      timer_(socket_.get_executor()),
      inbox_(config.max_line_bytes),
      id_(id),
      telemetry_(0.0, tick_period_s),
      queue_(config.send_queue_telemetry) {
  boost::system::error_code ec;
  const auto ep = socket_.remote_endpoint(ec);
  peer_address_ = ec ? std::string("?") : ep.address().to_string();
  peer_ = ec ? std::string("?") : peer_address_ + ":" + std::to_string(ep.port());
}

void Session::start(std::chrono::steady_clock::duration handshake_timeout) {
  boost::system::error_code ec;
  socket_.set_option(tcp::no_delay(true), ec);
  socket_.set_option(asio::socket_base::keep_alive(true), ec);
  if (config_.send_buffer_bytes > 0) {
    // A small kernel buffer makes a stalled reader's backlog sit in our
    // bounded queue (where the oldest telemetry is dropped) instead.
    socket_.set_option(asio::socket_base::send_buffer_size(static_cast<int>(config_.send_buffer_bytes)), ec);
  }
  timer_.expires_after(handshake_timeout);
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& e) {
    if (!e && self->unauthenticated()) {
      self->fail_and_close(std::nullopt, proto::code::handshake_timeout, "no complete handshake in time");
    }
  });
  heard_at_ = host_.link_now();
  read();
}

void Session::identify(proto::Role role, std::string name, bool takeover) {
  role_ = role;
  name_ = std::move(name);
  takeover_ = takeover;
}

void Session::challenged(std::string nonce) {
  nonce_ = std::move(nonce);
  phase_ = Phase::auth;
}

void Session::welcomed() {
  phase_ = Phase::ready;
  timer_.cancel();
}

bool Session::telemetry_due(double t_s, bool every_tick) noexcept {
  if (!every_tick) return telemetry_.take(t_s);
  telemetry_.mark(t_s);
  return true;
}

void Session::hear_unread_bytes() {
  // Only bytes that came since the last look: a dead link's last bytes,
  // unread behind a paused session, must not keep its lease for ever.
  boost::system::error_code ec;
  const std::size_t waiting = socket_.available(ec);
  if (!ec && waiting > unread_bytes_seen_) heard_at_ = host_.link_now();
  unread_bytes_seen_ = ec ? 0 : waiting;
}

void Session::send(std::shared_ptr<const std::string> line, bool droppable) {
  if (phase_ == Phase::closing) return;
  if (!droppable && queue_.kept() + 1 > config_.send_queue_hard_max) {
    overflow();
    return;
  }
  queue_.push(std::move(line), droppable);
  if (!writing_) write_next();
}

void Session::overflow() {
  spdlog::warn("client {} ({}) does not read: more than {} replies and events unsent, closing it", id_, peer_,
               config_.send_queue_hard_max);
  // The line being written stays: part of it may already be on the wire,
  // and a cut line would garble the last one the client can still read.
  queue_.clear_waiting();
  const auto line = std::make_shared<const std::string>(proto::encode(proto::make_error(
      std::nullopt, proto::code::send_queue_overflow,
      "more than " + std::to_string(config_.send_queue_hard_max) +
          " replies and events waited unsent (this client does not read): closing this connection")));
  queue_.push(line, false);
  close_after_flush();
}

void Session::fail_and_close(std::optional<std::uint64_t> id, std::string_view code, std::string_view message) {
  if (phase_ == Phase::closing) return;
  send_json(proto::make_error(id, code, message));
  close_after_flush();
}

void Session::close_after_flush() {
  if (phase_ == Phase::closing) return;
  phase_ = Phase::closing;
  paused_ = false;
  waiting_.reset();
  // A client that never reads never lets the queue flush, and one that
  // never closes never ends the drain: both are bounded.
  timer_.expires_after(kCloseLinger);
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& e) {
    if (!e) self->close_now();
  });
  if (!writing_) write_next();
}

void Session::finish_close() {
  if (closed_) return;
  if (host_.stopping()) {
    close_now();  // the daemon is stopping: no lingering
    return;
  }
  boost::system::error_code ec;
  socket_.shutdown(tcp::socket::shutdown_send, ec);
  if (ec) {
    close_now();
    return;
  }
  draining_ = true;
  read();
}

void Session::close_now() {
  if (closed_) return;
  closed_ = true;
  phase_ = Phase::closing;
  waiting_.reset();
  boost::system::error_code ec;
  socket_.shutdown(tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  timer_.cancel();
  // Deferred: the caller may be iterating over the server's sessions.
  asio::post(socket_.get_executor(), [self = shared_from_this()] { self->host_.on_closed(self->id_); });
}

void Session::loop_answered() {
  if (loop_pending_ > 0) --loop_pending_;
  resume_if_paused();
}

void Session::read() {
  if (read_pending_ || closed_) return;
  read_pending_ = true;
  socket_.async_read_some(asio::buffer(buf_), [self = shared_from_this()](const boost::system::error_code& ec,
                                                                         std::size_t n) {
    self->read_pending_ = false;
    if (self->closed_) return;
    if (ec) {
      self->close_now();  // the client closed (its EOF also ends a drain) or the socket failed
      return;
    }
    if (self->draining_) {
      self->read();  // closing: what the client still sends is discarded
      return;
    }
    if (self->phase_ == Phase::closing) return;
    self->heard_at_ = self->host_.link_now();
    self->inbox_.feed(std::string_view(self->buf_.data(), n));
    self->process_input();
  });
}

bool Session::must_pause() const noexcept {
  return in_flight() >= config_.max_requests_in_flight || (waiting_ && busy());
}

void Session::hold(proto::Message m) {
  waiting_ = std::move(m);
  paused_ = true;  // process_input() stops after the line that is being handled
}

void Session::tick_done(std::uint64_t tick, bool stepping) {
  if (awaited_tick_ == 0 || (stepping && tick < awaited_tick_)) return;
  awaited_tick_ = 0;
  resume_if_paused();
}

void Session::lease_applied(std::uint64_t epoch) {
  if (awaited_epoch_ == 0 || epoch < awaited_epoch_) return;
  awaited_epoch_ = 0;
  resume_if_paused();
}

void Session::process_input() {
  while (phase_ != Phase::closing) {
    if (must_pause()) {
      // Back-pressure or ordering: the rest stays in inbox_ and in the
      // kernel, and the client's writes block, until it has read some of
      // its replies or the loop has answered.
      paused_ = true;
      return;
    }
    if (waiting_) {
      proto::Message m = std::move(*waiting_);
      waiting_.reset();
      host_.on_message(shared_from_this(), std::move(m));
      continue;
    }
    auto line = inbox_.next_line();
    if (!line) break;
    auto m = proto::decode(*line);
    if (!m) {
      send_json(proto::make_error(std::nullopt, m.error().code, m.error().message));
      continue;
    }
    host_.on_message(shared_from_this(), std::move(*m));
  }
  if (phase_ == Phase::closing) return;
  if (inbox_.overflowed()) {
    fail_and_close(std::nullopt, proto::code::line_too_long,
                   "line longer than " + std::to_string(config_.max_line_bytes) +
                       " bytes: framing lost, closing this connection");
    return;
  }
  read();
}

void Session::resume_if_paused() {
  if (!paused_ || phase_ == Phase::closing || must_pause()) return;
  paused_ = false;
  // Deferred: this runs inside write completions and the server's reply
  // loop, which must not re-enter request handling.
  asio::post(socket_.get_executor(), [self = shared_from_this()] {
    if (!self->closed_ && self->phase_ != Phase::closing && !self->paused_) self->process_input();
  });
}

void Session::write_next() {
  if (queue_.empty()) {
    writing_ = false;
    if (phase_ == Phase::closing) finish_close();
    return;
  }
  writing_ = true;
  auto data = queue_.start_front();
  asio::async_write(socket_, asio::buffer(*data),
                    [self = shared_from_this(), data](const boost::system::error_code& ec, std::size_t) {
                      if (self->closed_) return;
                      if (ec) {
                        self->queue_.clear();
                        self->writing_ = false;
                        self->close_now();
                        return;
                      }
                      self->queue_.pop_front();
                      self->resume_if_paused();
                      self->write_next();
                    });
}

}  // namespace obms
