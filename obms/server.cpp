// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler (boost/asio/detail/impl/scheduler.ipp) once it is inlined here.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/server.hpp"

#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <cmath>

#include "proto/auth.hpp"
#include "proto/messages.hpp"

namespace obms {

using proto::Json;
using tcp = asio::ip::tcp;

namespace {
constexpr const char* kServerName = "obms/0.1.0";
}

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

  void start() {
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

  /// Queues one line. Telemetry (droppable) beyond the bound loses the
  /// oldest queued telemetry; other lines beyond the hard bound drop the client.
  void send(std::shared_ptr<const std::string> line, bool droppable) {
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
    } else if (++pending_important_ > server_.config_.server.send_queue_hard_max) {
      spdlog::warn("client {} ({}) does not read its replies: dropped", id_, peer_);
      queue_.clear();
      writing_ = false;
      close_now();
      return;
    }
    queue_.push_back(Outgoing{std::move(line), droppable});
    if (!writing_) write_next();
  }

  void send_json(const Json& j) { send(std::make_shared<const std::string>(proto::encode(j)), false); }

  /// Sends an error line and then closes (framing lost, auth failed, ...).
  void fail_and_close(std::optional<std::uint64_t> id, std::string_view code, std::string_view message) {
    if (phase_ == Phase::closing) return;
    send_json(proto::make_error(id, code, message));
    close_after_flush();
  }

  void close_after_flush() {
    if (phase_ == Phase::closing) return;
    phase_ = Phase::closing;
    timer_.cancel();
    if (!writing_) close_now();
  }

  void close_now() {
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

 private:
  struct Outgoing {
    std::shared_ptr<const std::string> data;
    bool droppable;
  };

  void read() {
    socket_.async_read_some(asio::buffer(buf_), [self = shared_from_this()](const boost::system::error_code& ec,
                                                                           std::size_t n) {
      if (ec) {
        self->close_now();
        return;
      }
      if (self->phase_ == Phase::closing) return;
      self->inbox_.feed(std::string_view(self->buf_.data(), n));
      while (self->phase_ != Phase::closing) {
        auto line = self->inbox_.next_line();
        if (!line) break;
        auto m = proto::decode(*line);
        if (!m) {
          self->send_json(proto::make_error(std::nullopt, m.error().code, m.error().message));
          continue;
        }
        self->server_.handle(self, std::move(*m));
      }
      if (self->inbox_.overflowed()) {
        self->fail_and_close(std::nullopt, proto::code::line_too_long,
                             "line longer than " + std::to_string(self->server_.config_.server.max_line_bytes) +
                                 " bytes: framing lost, closing this connection");
        return;
      }
      if (self->phase_ != Phase::closing) self->read();
    });
  }

  void write_next() {
    if (queue_.empty()) {
      writing_ = false;
      if (phase_ == Phase::closing) close_now();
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
                        self->write_next();
                      });
  }

  std::array<char, 16384> buf_{};
  std::deque<Outgoing> queue_;
  bool writing_ = false;
  bool closed_ = false;
  std::size_t pending_important_ = 0;
};

Server::Server(asio::io_context& io, const Config& config, Blackboard& board, common::Clock& clock, ServerInfo info)
    : io_(io),
      config_(config),
      board_(board),
      clock_(clock),
      info_(std::move(info)),
      acceptor_(io),
      wake_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      wake_(io) {
  if (wake_fd_ >= 0) wake_.assign(wake_fd_);
}

Server::~Server() {
  boost::system::error_code ec;
  wake_.close(ec);
}

common::Result<void> Server::listen() {
  const std::string where = config_.server.listen_host + ":" + std::to_string(config_.server.listen_port);
  if (wake_fd_ < 0) return common::fail("io", "cannot create the eventfd the control loop wakes the server with");
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config_.server.listen_host == "localhost" ? "127.0.0.1"
                                                                                          : config_.server.listen_host,
                                              ec);
  if (ec) return common::fail("bad_config", "listen address " + where + ": not an IP address (" + ec.message() + ")");
  const tcp::endpoint ep(address, config_.server.listen_port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) return common::fail("io", "cannot listen on " + where + ": " + ec.message());
  return {};
}

std::uint16_t Server::port() const {
  boost::system::error_code ec;
  const auto ep = acceptor_.local_endpoint(ec);
  return ec ? 0 : ep.port();
}

void Server::start() {
  accept();
  read_wake();
}

void Server::wake() noexcept {
  const std::uint64_t one = 1;
  // A full counter means io is already due to wake; nothing to do.
  [[maybe_unused]] const auto n = ::write(wake_fd_, &one, sizeof one);
}

void Server::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, tcp::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted && !shutting_down_) {
        spdlog::warn("accept failed: {}", ec.message());
        accept();
      }
      return;
    }
    const std::uint64_t id = next_id_++;
    auto s = std::make_shared<Session>(*this, std::move(socket), id);
    if (sessions_.size() >= config_.server.max_clients) {
      sessions_.emplace(id, s);
      s->start();
      s->fail_and_close(std::nullopt, "too_many_clients",
                        "obms serves at most " + std::to_string(config_.server.max_clients) + " clients");
    } else {
      sessions_.emplace(id, s);
      s->start();
      spdlog::debug("client {} connected from {}", id, s->peer_);
    }
    accept();
  });
}

void Server::read_wake() {
  wake_.async_read_some(asio::buffer(&wake_buffer_, sizeof wake_buffer_),
                        [this](const boost::system::error_code& ec, std::size_t) {
                          if (ec) return;
                          on_wake();
                          read_wake();
                        });
}

void Server::remove(std::uint64_t id) {
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return;
  auto keep = it->second;  // the session may be running the caller
  sessions_.erase(it);
  if (keep->phase_ == Session::Phase::closing && !keep->name_.empty()) {
    spdlog::info("client {} ({}, {}) disconnected", id, keep->name_, keep->peer_);
  }
  if (holder_ == id) set_holder(0, "disconnected");
  if (shutting_down_ && sessions_.empty() && shutdown_done_) {
    auto done = std::move(shutdown_done_);
    shutdown_done_ = nullptr;
    if (shutdown_timer_) shutdown_timer_->cancel();
    done();
  }
}

Json Server::operator_json() const {
  if (holder_ == 0) return nullptr;
  const auto it = sessions_.find(holder_);
  if (it == sessions_.end()) return nullptr;
  return Json{{"client_id", holder_}, {"name", it->second->name_}};
}

void Server::set_holder(std::uint64_t id, const char* reason) {
  holder_ = id;
  board_.set_lease(id);
  broadcast(proto::make_event("lease", Json{{"operator", operator_json()}, {"reason", reason}}));
  spdlog::info("operator lease: {} ({})", id == 0 ? std::string("none") : "client " + std::to_string(id), reason);
}

void Server::broadcast(const Json& message) {
  auto line = std::make_shared<const std::string>(proto::encode(message));
  for (auto& [id, s] : sessions_) {
    if (s->phase_ == Session::Phase::ready) s->send(line, false);
  }
}

const std::string& Server::token_for(proto::Role role) const {
  return role == proto::Role::control ? config_.auth.control_token : config_.auth.monitor_token;
}

void Server::handle(const std::shared_ptr<Session>& s, proto::Message m) {
  switch (s->phase_) {
    case Session::Phase::hello:
      if (m.type == "hello") {
        handle_hello(s, m);
      } else {
        s->send_json(proto::make_error(m.id, proto::code::not_ready, "send hello first (PROTOCOL.md section 3)"));
      }
      return;
    case Session::Phase::auth:
      if (m.type == "auth") {
        handle_auth(s, m);
      } else {
        s->send_json(proto::make_error(m.id, proto::code::not_ready, "answer the challenge with auth first"));
      }
      return;
    case Session::Phase::ready:
      handle_request(s, m);
      return;
    case Session::Phase::closing:
      return;
  }
}

void Server::handle_hello(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto version = proto::get_uint(m.body, "version", proto::kMaxJsonInteger, "hello");
  if (!version) return s->fail_and_close(m.id, version.error().code, version.error().message);
  if (static_cast<std::int64_t>(*version) != proto::kVersion) {
    return s->fail_and_close(m.id, proto::code::bad_version,
                             "protocol version " + std::to_string(*version) + " is not supported (supported: 1)");
  }
  auto role = proto::get_string(m.body, "role", 16, "hello");
  if (!role) return s->fail_and_close(m.id, role.error().code, role.error().message);
  const auto r = proto::parse_role(*role);
  if (!r) return s->fail_and_close(m.id, proto::code::bad_field, "hello.role: '" + *role + "' is not control or monitor");
  auto name = proto::get_string(m.body, "name", 64, "hello");
  if (!name) return s->fail_and_close(m.id, name.error().code, name.error().message);
  if (proto::has(m.body, "takeover")) {
    auto t = proto::get_bool(m.body, "takeover", "hello");
    if (!t) return s->fail_and_close(m.id, t.error().code, t.error().message);
    s->takeover_ = *t;
  }
  s->role_ = *r;
  s->name_ = *name;
  if (!token_for(*r).empty()) {
    s->nonce_ = proto::random_nonce_hex();
    s->phase_ = Session::Phase::auth;
    s->send_json(Json{{"type", "challenge"}, {"nonce", s->nonce_}});
    return;
  }
  grant(s);
}

void Server::handle_auth(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto mac = proto::get_string(m.body, "hmac", 128, "auth");
  if (!mac) return s->fail_and_close(m.id, mac.error().code, mac.error().message);
  const std::string expected = proto::auth_response(token_for(s->role_), s->role_, s->nonce_);
  if (!proto::constant_time_equal(*mac, expected)) {
    spdlog::warn("client {} ({}) failed authentication as {}", s->id_, s->peer_, proto::to_string(s->role_));
    return s->fail_and_close(m.id, proto::code::auth_failed,
                             "wrong token for role " + std::string(proto::to_string(s->role_)));
  }
  grant(s);
}

void Server::grant(const std::shared_ptr<Session>& s) {
  if (shutting_down_) return s->fail_and_close(std::nullopt, proto::code::shutting_down, "obms is stopping");
  bool took_over = false;
  if (s->role_ == proto::Role::control && holder_ != 0 && holder_ != s->id_) {
    const auto it = sessions_.find(holder_);
    const std::string holder_name = it != sessions_.end() ? it->second->name_ : "?";
    if (!s->takeover_ || !config_.server.allow_takeover) {
      return s->fail_and_close(
          std::nullopt, proto::code::lease_held,
          "the operator lease is held by '" + holder_name + "' (client " + std::to_string(holder_) + ")" +
              (config_.server.allow_takeover ? "; connect with takeover to take it" : "; takeover is disabled"));
    }
    if (it != sessions_.end()) {
      it->second->role_ = proto::Role::monitor;
      it->second->send_json(proto::make_event(
          "lease_lost", Json{{"reason", "taken_over"}, {"by", Json{{"client_id", s->id_}, {"name", s->name_}}}}));
    }
    took_over = true;
  }
  s->phase_ = Session::Phase::ready;
  s->timer_.cancel();
  const bool control = s->role_ == proto::Role::control;
  if (control) holder_ = s->id_;  // before welcome, so welcome says lease: true
  s->send_json(welcome_object(*s));
  spdlog::info("client {} '{}' ({}) welcomed as {}", s->id_, s->name_, s->peer_, proto::to_string(s->role_));
  if (control) set_holder(s->id_, took_over ? "taken_over" : "granted");
}

Json Server::welcome_object(const Session& s) const {
  Json sonar_angles = Json::array();
  Json sonar_min = Json::array();
  Json sonar_max = Json::array();
  for (const auto& sp : info_.robot.sonars) {
    sonar_angles.push_back(sp.angle_deg);
    sonar_min.push_back(sp.min_range_m);
    sonar_max.push_back(sp.max_range_m);
  }
  return Json{{"type", "welcome"},
              {"version", proto::kVersion},
              {"server", kServerName},
              {"client_id", s.id_},
              {"role", proto::to_string(s.role_)},
              {"lease", holder_ == s.id_},
              {"control_rate_hz", config_.control.rate_hz},
              {"clock", to_string(config_.control.clock)},
              {"hal", info_.hal},
              {"simulated", info_.simulated},
              {"world", info_.world ? Json(*info_.world) : Json(nullptr)},
              {"deadman_s", config_.safety.deadman_s},
              {"max_line_bytes", config_.server.max_line_bytes},
              {"modes", info_.modes},
              {"robot", Json{{"sonar_count", info_.robot.sonars.size()},
                             {"sonar_angles_deg", sonar_angles},
                             {"sonar_min_m", sonar_min},
                             {"sonar_max_m", sonar_max},
                             {"has_compass", info_.robot.has_compass},
                             {"wheel_radius_m", info_.robot.wheel_radius_m},
                             {"wheel_base_m", info_.robot.wheel_base_m},
                             {"max_wheel_speed_rad_s", info_.robot.max_wheel_speed_rad_s}}},
              {"limits", Json{{"max_wheel_speed_rad_s", info_.max_wheel_speed_rad_s},
                              {"max_wheel_accel_rad_s2", info_.max_wheel_accel_rad_s2}}}};
}

Json Server::status_object() const {
  std::size_t controls = 0;
  std::size_t monitors = 0;
  for (const auto& [id, s] : sessions_) {
    if (s->phase_ != Session::Phase::ready) continue;
    (s->role_ == proto::Role::control ? controls : monitors) += 1;
  }
  const Snapshot& n = snap_;
  return Json{{"mode", n.mode.view()},
              {"learning", n.learning},
              {"operator", operator_json()},
              {"units", n.units},
              {"estop", n.mode.view() == "estop" || n.frame.estop},
              {"fault", n.fault.empty() ? Json(nullptr) : Json(n.fault.view())},
              {"tick", n.tick},
              {"t", common::to_seconds(n.t)},
              {"clock", to_string(config_.control.clock)},
              {"lockstep", n.lockstep_client != 0},
              {"deadman", n.deadman},
              {"neutral_required", n.neutral_required},
              {"teaching", teaching_json(n)},
              {"clients", Json{{"control", controls}, {"monitor", monitors}}},
              {"model", Json{{"units", n.units},
                             {"inputs", n.network_inputs},
                             {"outputs", 2},
                             {"observations", n.observations},
                             {"name", n.model_name.empty() ? Json(nullptr) : Json(n.model_name.view())}}},
              {"session", n.session_id != 0 ? Json(n.session_id) : Json(nullptr)},
              {"store", store_status_ ? store_status_() : Json(nullptr)}};
}

void Server::handle_request(const std::shared_ptr<Session>& s, const proto::Message& m) {
  const auto& t = m.type;
  auto reply = [&](Json result) {
    if (m.id) s->send_json(proto::make_reply(*m.id, std::move(result)));
  };
  auto error = [&](std::string_view code, std::string_view message) {
    s->send_json(proto::make_error(m.id, code, message));
  };
  const bool holder = holder_ == s->id_;
  if (t == "ping") {
    board_.latest(snap_);
    return reply(Json{{"t", common::to_seconds(clock_.now())}});
  }
  if (t == "status") {
    board_.latest(snap_);
    return reply(status_object());
  }
  if (t == "subscribe") {
    auto rate = proto::get_number(m.body, "rate_hz", 0.0, 1000.0, "subscribe");
    if (!rate) return error(rate.error().code, rate.error().message);
    s->rate_hz_ = std::min(*rate, config_.control.rate_hz);
    s->last_sent_t_ = -1e300;
    return reply(Json{{"rate_hz", s->rate_hz_}});
  }
  if (t == "hello" || t == "auth") return error(proto::code::bad_message, t + ": the handshake is already done");

  static const std::array<std::string_view, 20> loop_requests = {
      "set_mode", "set_learning", "estop", "reset", "model_info", "model_save", "model_load",
      "model_reset", "model_consolidate", "lockstep", "sim_place", "sim_noise", "sim_reseed", "drive",
      "session_start", "session_stop", "session_list", "replay", "replay_stop", "retrain"};
  bool known = t == "release" || t == "step";
  for (auto name : loop_requests) known = known || name == t;
  if (!known) return error(proto::code::unknown_type, "no request '" + t + "' (PROTOCOL.md section 7)");

  const bool monitor_allowed =
      t == "model_info" || t == "session_list" || (t == "estop" && config_.server.monitor_may_estop);
  if (s->role_ == proto::Role::monitor && !monitor_allowed) {
    return error(proto::code::forbidden, "monitors are read-only: '" + t + "' needs a control client with the lease");
  }
  if (!holder && !monitor_allowed) {
    return error(proto::code::forbidden, "'" + t + "' needs the operator lease, which this client does not hold");
  }
  if (t == "drive") return handle_drive(s, m);
  if (t == "release") {
    set_holder(0, "released");
    s->role_ = proto::Role::monitor;
    return reply(Json::object());
  }
  if (t == "step") {
    auto tick = proto::get_uint(m.body, "tick", proto::kMaxJsonInteger, "step");
    if (!tick) return error(tick.error().code, tick.error().message);
    board_.latest(snap_);
    if (config_.control.clock != ClockKind::lockstep) {
      return error(proto::code::not_lockstep, "step needs the lock-step clock (obms --clock lockstep)");
    }
    if (*tick > snap_.tick) {
      return error(proto::code::bad_tick, "step.tick " + std::to_string(*tick) + " is ahead of the current tick " +
                                              std::to_string(snap_.tick));
    }
    board_.ack_tick(s->id_, *tick);
    return reply(Json{{"tick", *tick}});
  }
  LoopRequest r;
  r.client_id = s->id_;
  r.lease_holder = holder;
  r.id = m.id;
  r.type = t;
  r.body = m.body;
  if (t == "session_start") r.body["_lease_name"] = s->name_;  // the default operator name
  board_.push_request(std::move(r));
}

void Server::handle_drive(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto error = [&](std::string_view code, std::string_view message) {
    s->send_json(proto::make_error(m.id, code, message));
  };
  auto seq = proto::get_uint(m.body, "seq", proto::kMaxJsonInteger, "drive");
  if (!seq) return error(seq.error().code, seq.error().message);
  constexpr double kSane = 1000.0;  // beyond any robot; the limits clip the rest
  hal::WheelCommand cmd;
  if (proto::has(m.body, "left") || proto::has(m.body, "right") || !proto::has(m.body, "linear_m_s")) {
    auto l = proto::get_number(m.body, "left", -kSane, kSane, "drive");
    if (!l) return error(l.error().code, l.error().message);
    auto r = proto::get_number(m.body, "right", -kSane, kSane, "drive");
    if (!r) return error(r.error().code, r.error().message);
    cmd = {*l, *r};
  } else {
    auto v = proto::get_number(m.body, "linear_m_s", -kSane, kSane, "drive");
    if (!v) return error(v.error().code, v.error().message);
    auto w = proto::get_number(m.body, "angular_rad_s", -kSane, kSane, "drive");
    if (!w) return error(w.error().code, w.error().message);
    const double half = 0.5 * info_.robot.wheel_base_m * *w;
    cmd = {(*v - half) / info_.robot.wheel_radius_m, (*v + half) / info_.robot.wheel_radius_m};
  }
  board_.latest(snap_);
  bool drive_mode = false;
  for (const auto& name : info_.drive_modes) drive_mode = drive_mode || name == snap_.mode.view();
  if (!drive_mode) {
    return error(proto::code::wrong_mode, "drive is not accepted in mode " + std::string(snap_.mode.view()) +
                                              " (set_mode teleop or autonomous first)");
  }
  const double eps = config_.safety.neutral_rad_s;
  const bool neutral = std::fabs(cmd.left_rad_s) <= eps && std::fabs(cmd.right_rad_s) <= eps;
  if (!board_.post_drive(s->id_, *seq, cmd, clock_.now(), neutral)) {
    return error(proto::code::stale_command,
                 "drive.seq " + std::to_string(*seq) + " is not newer than the last command: dropped");
  }
  if (m.id) s->send_json(proto::make_reply(*m.id, Json{{"seq", *seq}}));
}

void Server::on_wake() {
  board_.latest(snap_);
  if (snap_.mode_changes != last_mode_changes_) {
    last_mode_changes_ = snap_.mode_changes;
    broadcast(proto::make_event("mode", Json{{"mode", snap_.mode.view()},
                                             {"previous", snap_.previous_mode.view()},
                                             {"reason", to_string(snap_.mode_reason)}}));
  }
  if (snap_.faults != last_faults_) {
    last_faults_ = snap_.faults;
    broadcast(proto::make_event("fault", Json{{"message", snap_.fault.view()}}));
  }
  if (snap_.deadman_trips != last_deadman_trips_) {
    last_deadman_trips_ = snap_.deadman_trips;
    const auto it = sessions_.find(holder_);
    if (it != sessions_.end()) it->second->send_json(proto::make_event("deadman", Json{{"t", common::to_seconds(snap_.t)}}));
  }
  for (auto& reply : board_.take_replies()) {
    const auto it = sessions_.find(reply.client_id);
    if (reply.client_id == 0 && reply.send) broadcast(reply.message);  // an event for everyone (recording)
    if (it != sessions_.end() && reply.send) it->second->send_json(reply.message);
  }
  if (snap_.tick == last_tick_) return;
  last_tick_ = snap_.tick;

  // One encoding per tick, shared by every client with nothing dropped.
  std::string prefix;
  std::shared_ptr<const std::string> common_line;
  const double t_s = common::to_seconds(snap_.t);
  const double period = 1.0 / config_.control.rate_hz;
  for (auto& [id, s] : sessions_) {
    if (s->phase_ != Session::Phase::ready) continue;
    const bool lockstepper = snap_.lockstep_client == id;
    if (!lockstepper) {
      if (s->rate_hz_ <= 0.0) continue;
      if (t_s - s->last_sent_t_ < 1.0 / s->rate_hz_ - 0.5 * period) continue;
    }
    s->last_sent_t_ = t_s;
    if (prefix.empty()) {
      proto::Telemetry tm;
      tm.t_s = t_s;
      tm.tick = snap_.tick;
      tm.mode = std::string(snap_.mode.view());
      tm.learning = snap_.learning;
      tm.sonar_m.assign(snap_.frame.sonar_range_m.begin(),
                        snap_.frame.sonar_range_m.begin() + static_cast<std::ptrdiff_t>(std::min(snap_.frame.sonar_count, hal::kMaxSonars)));
      tm.heading_deg = snap_.frame.compass_heading_deg;
      tm.caster_deg = snap_.frame.caster_angle_deg;
      tm.wheel_cmd_rad_s = {snap_.wheel_cmd.left_rad_s, snap_.wheel_cmd.right_rad_s};
      tm.wheel_meas_rad_s = {snap_.frame.wheel_speed_rad_s[0], snap_.frame.wheel_speed_rad_s[1]};
      if (snap_.operator_cmd) tm.operator_cmd_rad_s = std::array<double, 2>{snap_.operator_cmd->left_rad_s, snap_.operator_cmd->right_rad_s};
      tm.learner_out_rad_s = snap_.learner_out;
      if (snap_.perturbation) {
        tm.perturb_rad_s = std::array<double, 2>{snap_.perturbation->left_rad_s, snap_.perturbation->right_rad_s};
      }
      tm.bumpers = snap_.frame.bumper_bits;
      tm.estop = snap_.frame.estop || snap_.mode.view() == "estop";
      if (!snap_.fault.empty()) tm.fault = std::string(snap_.fault.view());
      tm.deadman = snap_.deadman;
      tm.neutral_required = snap_.neutral_required;
      tm.intervention = snap_.intervention;
      tm.seq = snap_.last_applied_seq;
      tm.units = snap_.units;
      if (holder_ != 0) {
        const auto h = sessions_.find(holder_);
        if (h != sessions_.end()) tm.operator_info = proto::OperatorInfo{holder_, h->second->name_};
      }
      tm.lockstep = snap_.lockstep_client != 0;
      if (snap_.frame.truth) {
        tm.truth = proto::TruthPose{snap_.frame.truth->x_m, snap_.frame.truth->y_m,
                                    snap_.frame.truth->heading_rad * 180.0 / M_PI};
      }
      Json j = proto::to_json(tm);
      j.erase("dropped");
      if (snap_.session_id != 0 || store_status_) j["session"] = snap_.session_id != 0 ? Json(snap_.session_id) : Json(nullptr);
      if (snap_.replay.active) {
        const auto& rp = snap_.replay;
        j["replay"] = Json{{"session", rp.session}, {"tick", rp.tick}, {"t", common::to_seconds(rp.t)},
                           {"mode", rp.mode.view()}, {"rate", rp.rate}, {"played", rp.played}, {"samples", rp.samples}};
      }
      prefix = j.dump(-1, ' ', false, Json::error_handler_t::replace);
      prefix.pop_back();  // the closing brace; "dropped" is per client
      common_line = std::make_shared<const std::string>(prefix + ",\"dropped\":0}\n");
    }
    if (s->dropped_ == 0) {
      s->send(common_line, !lockstepper);
    } else {
      s->send(std::make_shared<const std::string>(prefix + ",\"dropped\":" + std::to_string(s->dropped_) + "}\n"),
              !lockstepper);
    }
  }
}

void Server::shutdown(std::string reason, std::function<void()> done) {
  shutting_down_ = true;
  boost::system::error_code ec;
  acceptor_.close(ec);
  on_wake();  // last replies and the final mode change go out first
  broadcast(proto::make_event("shutdown", Json{{"reason", reason}}));
  shutdown_done_ = std::move(done);
  std::vector<std::shared_ptr<Session>> all;
  for (auto& [id, s] : sessions_) all.push_back(s);
  for (auto& s : all) s->close_after_flush();
  if (sessions_.empty()) {
    if (shutdown_done_) {
      auto d = std::move(shutdown_done_);
      shutdown_done_ = nullptr;
      d();
    }
    return;
  }
  shutdown_timer_ = std::make_unique<asio::steady_timer>(io_, std::chrono::seconds(1));
  shutdown_timer_->async_wait([this](const boost::system::error_code& e) {
    if (e) return;
    std::vector<std::shared_ptr<Session>> rest;
    for (auto& [id, s] : sessions_) rest.push_back(s);
    for (auto& s : rest) s->close_now();
  });
}

}  // namespace obms
