// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler (boost/asio/detail/impl/scheduler.ipp) once it is inlined here.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/server.hpp"
#include "obms/net/mqtt_publisher.hpp"
#include "obms/net/watcher_feed.hpp"
#include "obms/net/request_decoder.hpp"
#include "obms/net/session.hpp"
#include "obms/net/telemetry_encoder.hpp"
#include "obms/control/request_table.hpp"
#include "obms/learner.hpp"
#include "obms/modes/registry.hpp"
#include "common/diff_drive.hpp"

#include <spdlog/spdlog.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <cmath>

#include "proto/auth.hpp"
#include "proto/messages.hpp"

namespace obms {

using proto::Json;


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

void Server::set_modes(const ModeRegistry& modes) {
  info_.modes = modes.state_names();
  info_.drive_modes = modes.drive_names();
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

std::optional<proto::OperatorInfo> Server::holder_info() const {
  const auto it = holder_ == 0 ? sessions_.end() : sessions_.find(holder_);
  if (it == sessions_.end()) return std::nullopt;
  return proto::OperatorInfo{holder_, it->second->name_};
}

void Server::set_holder(std::uint64_t id, const char* reason) {
  holder_ = id;
  board_.set_lease(id);
  watch_holder();
  broadcast(proto::to_json(proto::LeaseEvent{holder_info(), reason}));
  spdlog::info("operator lease: {} ({})", id == 0 ? std::string("none") : "client " + std::to_string(id), reason);
}

void Server::broadcast(const Json& message) {
  if (watchers_ != nullptr) watchers_->event(message);  // a copy posted to the watchers' thread
  auto line = std::make_shared<const std::string>(proto::encode(message));
  for (auto& [id, s] : sessions_) {
    if (s->phase_ == Session::Phase::ready) s->send(line, false);
  }
}

const std::string& Server::token_for(proto::Role role) const {
  return role == proto::Role::control ? config_.auth.control_token : config_.auth.monitor_token;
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
              {"operator", proto::to_json(holder_info())},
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
              // The same fields as model_info's model object (Supervisor::model_object).
              {"model", Json{{"units", n.units},
                             {"inputs", n.network_inputs},
                             {"outputs", 2},
                             {"observations", n.observations},
                             {"samples_used", n.samples_used},
                             {"kept_samples", n.kept_samples},
                             {"preset", config_.learning.preset},
                             {"mirror", n.mirror},
                             {"input_kind", n.input_kind.view()},
                             {"compass_reference", compass_reference_json(config_.learning)},
                             {"name", n.model_name.empty() ? Json(nullptr) : Json(n.model_name.view())}}},
              {"session", n.session_id != 0 ? Json(n.session_id) : Json(nullptr)},
              {"store", store_status_ ? store_status_() : Json(nullptr)},
              {"mqtt", mqtt_ != nullptr ? mqtt_->status_json() : Json(nullptr)},
              {"loop", loop_status_ ? loop_status_() : Json(nullptr)}};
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
    if (!accept_transit(s, m)) return;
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

  const auto rule = find_request(t);
  if (!rule) return error(proto::code::unknown_type, "no request '" + t + "' (PROTOCOL.md section 7)");
  const bool monitor = s->role_ == proto::Role::monitor;
  if (!allowed(*rule, monitor, holder, config_.server.monitor_may_estop)) {
    if (monitor) return error(proto::code::forbidden, "monitors are read-only: '" + t + "' needs a control client with the lease");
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
  // Everything else runs on the control thread, as a typed command.
  if (rule->simulated_only && !info_.simulated) {
    return error(proto::code::not_simulated, t + " needs a simulated backend (this robot is real)");
  }
  auto command = decode_command(t, m.body, DecodeContext{s->name_});
  if (!command) return error(command.error().code, command.error().message);
  LoopRequest r;
  r.client_id = s->id_;
  r.lease_holder = holder;
  r.id = m.id;
  r.command = std::move(*command);
  s->loop_posted();  // pending until the control loop answers (back-pressure, obms/net/session.hpp)
  board_.push_request(std::move(r));
}

void Server::handle_drive(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto error = [&](std::string_view code, std::string_view message) {
    s->send_json(proto::make_error(m.id, code, message));
  };
  if (!accept_transit(s, m)) return;  // late: dropped before it can reach the wheels
  auto seq = proto::get_uint(m.body, "seq", proto::kMaxJsonInteger, "drive");
  if (!seq) return error(seq.error().code, seq.error().message);
  // Each velocity field is in [-kFieldMax, kFieldMax] (its own unit): beyond
  // any robot, so a number out of it is a client bug; within it, the motion
  // limits clip the wheel speeds (PROTOCOL.md section 7).
  constexpr double kFieldMax = 1000.0;
  const bool wheel_fields = proto::has(m.body, "left") || proto::has(m.body, "right");
  const bool body_fields = proto::has(m.body, "linear_m_s") || proto::has(m.body, "angular_rad_s");
  if (wheel_fields && body_fields) {
    return error(proto::code::bad_field,
                 "drive: give either left/right [rad/s] or linear_m_s/angular_rad_s [m/s, rad/s], not both");
  }
  if (!wheel_fields && !body_fields) {
    return error(proto::code::missing_field,
                 "drive.left: required (drive needs left and right [rad/s], or linear_m_s and angular_rad_s)");
  }
  hal::WheelCommand cmd;
  if (wheel_fields) {
    auto l = proto::get_number(m.body, "left", -kFieldMax, kFieldMax, "drive");
    if (!l) return error(l.error().code, l.error().message);
    auto r = proto::get_number(m.body, "right", -kFieldMax, kFieldMax, "drive");
    if (!r) return error(r.error().code, r.error().message);
    cmd = {*l, *r};
  } else {
    auto v = proto::get_number(m.body, "linear_m_s", -kFieldMax, kFieldMax, "drive");
    if (!v) return error(v.error().code, v.error().message);
    auto w = proto::get_number(m.body, "angular_rad_s", -kFieldMax, kFieldMax, "drive");
    if (!w) return error(w.error().code, w.error().message);
    const auto wheels = common::diff_drive::wheel_speeds({*v, *w}, {info_.robot.wheel_radius_m, info_.robot.wheel_base_m});
    cmd = {wheels[0], wheels[1]};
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
  switch (board_.post_drive(s->id_, *seq, cmd, clock_.now(), neutral)) {
    case DriveVerdict::accepted:
      break;
    case DriveVerdict::stale:
      return error(proto::code::stale_command, "drive.seq " + std::to_string(*seq) +
                                                   " is not newer than the last command of this lease: dropped");
    case DriveVerdict::not_holder:
      return error(proto::code::forbidden, "drive needs the operator lease, which this client does not hold");
    case DriveVerdict::neutral_required:
      return error(proto::code::neutral_required,
                   fmt::format("drive.seq {}: not applied: after a stop, a neutral command (both wheels within {} rad/s "
                               "of zero) must come first",
                               *seq, eps));
  }
  if (m.id) s->send_json(proto::make_reply(*m.id, Json{{"seq", *seq}}));
}

void Server::on_wake() {
  board_.latest(snap_);
  if (snap_.mode_changes != last_mode_changes_) {
    last_mode_changes_ = snap_.mode_changes;
    broadcast(proto::to_json(proto::ModeEvent{std::string(snap_.mode.view()), std::string(snap_.previous_mode.view()),
                                               to_string(snap_.mode_reason)}));
  }
  if (snap_.faults != last_faults_) {
    last_faults_ = snap_.faults;
    broadcast(proto::to_json(proto::FaultEvent{std::string(snap_.fault.view())}));
  }
  if (snap_.deadman_trips != last_deadman_trips_) {
    last_deadman_trips_ = snap_.deadman_trips;
    const auto it = sessions_.find(holder_);
    if (it != sessions_.end()) it->second->send_json(proto::to_json(proto::DeadmanEvent{common::to_seconds(snap_.t)}));
  }
  for (auto& reply : board_.take_replies()) {
    if (reply.client_id == 0) {
      if (reply.send) broadcast(reply.message);  // an event for everyone (recording)
      continue;
    }
    const auto it = sessions_.find(reply.client_id);
    if (it == sessions_.end()) continue;
    if (reply.send) it->second->send_json(reply.message);
    it->second->loop_answered();
  }
  if (snap_.tick == last_tick_) return;
  last_tick_ = snap_.tick;
  // One telemetry message per tick for every consumer (TCP clients, the
  // bridge, the broker), and one encoding shared by every TCP client with
  // nothing dropped.
  const proto::Telemetry telemetry = telemetry_of(snap_, holder_info(), static_cast<bool>(store_status_));
  if (watchers_ != nullptr) watchers_->tick(telemetry);  // a copy posted to the watchers' thread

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
      prefix = encode_telemetry_prefix(telemetry);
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
  broadcast(proto::to_json(proto::ShutdownEvent{reason}));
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
