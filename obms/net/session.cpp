// One client connection: the read loop (framing, decoding, handing lines to
// the server) and the bounded write queue (obms/net/session.hpp).

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/session.hpp"

#include <spdlog/spdlog.h>

namespace obms {

void Session::start() {
  boost::system::error_code ec;
  socket_.set_option(tcp::no_delay(true), ec);
  socket_.set_option(asio::socket_base::keep_alive(true), ec);
  if (server_.config_.server.send_buffer_bytes > 0) {
    // A small kernel buffer makes a stalled reader's backlog sit in our
    // bounded queue (where the oldest telemetry is dropped) instead.
    socket_.set_option(asio::socket_base::send_buffer_size(static_cast<int>(server_.config_.server.send_buffer_bytes)), ec);
  }
  const auto ep = socket_.remote_endpoint(ec);
  peer_ = ec ? std::string("?") : ep.address().to_string() + ":" + std::to_string(ep.port());
  timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
      std::chrono::duration<double>(server_.config_.server.handshake_timeout_s)));
  timer_.async_wait([self = shared_from_this()](const boost::system::error_code& e) {
    if (!e && self->phase_ != Phase::ready && self->phase_ != Phase::closing) {
      self->fail_and_close(std::nullopt, proto::code::handshake_timeout, "no complete handshake in time");
    }
  });
  read();
}

void Session::send(std::shared_ptr<const std::string> line, bool droppable) {
  if (phase_ == Phase::closing) return;
  if (droppable) {
    std::size_t queued = 0;
    for (std::size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) queued += queue_[i].droppable ? 1 : 0;
    if (queued >= server_.config_.server.send_queue_telemetry) {
      for (std::size_t i = writing_ ? 1 : 0; i < queue_.size(); ++i) {
        if (queue_[i].droppable) {
          queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
          ++dropped_;
          break;
        }
      }
    }
  } else if (pending_important_ + 1 > server_.config_.server.send_queue_hard_max) {
    overflow();
    return;
  } else {
    ++pending_important_;
  }
  queue_.push_back(Outgoing{std::move(line), droppable});
  if (!writing_) write_next();
}

void Session::overflow() {
  spdlog::warn("client {} ({}) does not read: more than {} replies and events unsent, closing it", id_, peer_,
               server_.config_.server.send_queue_hard_max);
  // The line being written stays: part of it may already be on the wire,
  // and a cut line would garble the last one the client can still read.
  const std::size_t keep = writing_ && !queue_.empty() ? 1 : 0;
  queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(keep), queue_.end());
  pending_important_ = keep == 1 && !queue_.front().droppable ? 1 : 0;
  const auto line = std::make_shared<const std::string>(proto::encode(proto::make_error(
      std::nullopt, proto::code::send_queue_overflow,
      "more than " + std::to_string(server_.config_.server.send_queue_hard_max) +
          " replies and events waited unsent (this client does not read): closing this connection")));
  queue_.push_back(Outgoing{line, false});
  ++pending_important_;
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
  if (server_.shutting_down_) {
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
  boost::system::error_code ec;
  socket_.shutdown(tcp::socket::shutdown_both, ec);
  socket_.close(ec);
  timer_.cancel();
  // Deferred: the caller may be iterating over the server's sessions.
  asio::post(socket_.get_executor(), [self = shared_from_this()] { self->server_.remove(self->id_); });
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
    self->heard_at_ = self->server_.link_clock_.now();
    self->inbox_.feed(std::string_view(self->buf_.data(), n));
    self->process_input();
  });
}

void Session::process_input() {
  const std::size_t limit = server_.config_.server.max_requests_in_flight;
  while (phase_ != Phase::closing) {
    if (in_flight() >= limit) {
      // Back-pressure: the rest stays in inbox_ and in the kernel, and the
      // client's writes block, until it has read some of its replies.
      paused_ = true;
      return;
    }
    auto line = inbox_.next_line();
    if (!line) break;
    auto m = proto::decode(*line);
    if (!m) {
      send_json(proto::make_error(std::nullopt, m.error().code, m.error().message));
      continue;
    }
    server_.handle(shared_from_this(), std::move(*m));
  }
  if (phase_ == Phase::closing) return;
  if (inbox_.overflowed()) {
    fail_and_close(std::nullopt, proto::code::line_too_long,
                   "line longer than " + std::to_string(server_.config_.server.max_line_bytes) +
                       " bytes: framing lost, closing this connection");
    return;
  }
  read();
}

void Session::resume_if_paused() {
  if (!paused_ || phase_ == Phase::closing || in_flight() >= server_.config_.server.max_requests_in_flight) return;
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
  auto data = queue_.front().data;
  asio::async_write(socket_, asio::buffer(*data),
                    [self = shared_from_this(), data](const boost::system::error_code& ec, std::size_t) {
                      if (self->closed_) return;
                      if (ec) {
                        self->queue_.clear();
                        self->writing_ = false;
                        self->close_now();
                        return;
                      }
                      if (!self->queue_.front().droppable && self->pending_important_ > 0) --self->pending_important_;
                      self->queue_.pop_front();
                      self->resume_if_paused();
                      self->write_next();
                    });
}

}  // namespace obms
