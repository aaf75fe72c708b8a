// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler (boost/asio/detail/impl/scheduler.ipp) once it is inlined here.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/server.hpp"
#include "obms/net/mqtt_publisher.hpp"
#include "obms/net/watcher_feed.hpp"
#include "obms/net/reply_encoder.hpp"
#include "obms/net/session.hpp"
#include "obms/net/telemetry_encoder.hpp"
#include "obms/learner.hpp"
#include "obms/modes/registry.hpp"
#include "common/diff_drive.hpp"
#include "common/version.hpp"

#include <boost/asio/post.hpp>
#include <spdlog/spdlog.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <utility>

#include "proto/messages.hpp"

namespace obms {

using proto::Json;

namespace {
constexpr std::chrono::milliseconds kAcceptBackoffMin{50};
constexpr std::chrono::milliseconds kAcceptBackoffMax{1000};
constexpr std::chrono::seconds kAcceptErrorLogEvery{10};

constexpr std::chrono::milliseconds kEvictMinAge{250};

int open_reserve_fd() noexcept { return ::open("/dev/null", O_RDONLY | O_CLOEXEC); }
}  // namespace

Server::Server(asio::io_context& io, const Config& config, Blackboard& board, common::Clock& clock, ServerInfo info)
    : io_(io),
      config_(config),
      board_(board),
      clock_(clock),
      info_(std::move(info)),
      reply_context_(reply_context_for(config)),
      acceptor_(io),
      wake_fd_(::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC)),
      wake_(io),
      sessions_(config.server),
      lease_(config.server.allow_takeover),
      router_(info_.simulated, config.server.monitor_may_estop),
      reserve_fd_(open_reserve_fd()) {
  if (wake_fd_ >= 0) wake_.assign(wake_fd_);
}

Server::~Server() {
  boost::system::error_code ec;
  wake_.close(ec);
  if (reserve_fd_ >= 0) ::close(reserve_fd_);
}

common::Result<void> Server::listen() {
  const std::string where = config_.server.listen_host + ":" + std::to_string(config_.server.listen_port);
  if (wake_fd_ < 0) return common::fail("io", "cannot create the eventfd the control loop wakes the server with");
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config_.server.listen_host == "localhost" ? "127.0.0.1"
                                                                                          : config_.server.listen_host,
                                              ec);
  if (ec) return common::fail("bad_config", "listen address " + where + ": not an IP address (" + ec.message() + ")");
  const asio::ip::tcp::endpoint ep(address, config_.server.listen_port);
  acceptor_.open(ep.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::ip::tcp::acceptor::reuse_address(true), ec);
  if (!ec) acceptor_.bind(ep, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  // Synchronous accepts (shedding a waiting connection when out of
  // descriptors) must never block the io thread; Asio's own async_accept
  // works either way.
  if (!ec) acceptor_.non_blocking(true, ec);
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

std::chrono::steady_clock::duration Server::handshake_timeout() const {
  double s = config_.server.handshake_timeout_s;
  // Many unfinished handshakes look like a flood: the newcomers get less
  // time, so the slots turn over quickly (an honest client answers in ms).
  if (2 * sessions_.unauthenticated() >= config_.server.max_unauthenticated) {
    s = std::min(s, config_.server.handshake_timeout_busy_s);
  }
  return std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(s));
}

void Server::accept() {
  acceptor_.async_accept([this](const boost::system::error_code& ec, asio::ip::tcp::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted && !shutting_down_) accept_failed(ec);
      return;
    }
    accept_backoff_ = std::chrono::milliseconds(0);
    // Lost to another thread's open() while it was lent out: take it back.
    if (reserve_fd_ < 0) reserve_fd_ = open_reserve_fd();
    const auto timeout = handshake_timeout();
    auto admitted = sessions_.admit(*this, std::move(socket), 1.0 / config_.control.rate_hz);
    auto& s = admitted.session;
    s->start(timeout);
    if (admitted.full) {
      s->fail_and_close(std::nullopt, proto::code::too_many_clients,
                        "obms serves at most " + std::to_string(config_.server.max_clients) + " clients");
    } else {
      spdlog::debug("client {} connected from {}", s->id(), s->peer());
    }
    accept();
  });
}

void Server::accept_failed(const boost::system::error_code& ec) {
  ++accept_errors_;
  const auto now = std::chrono::steady_clock::now();
  if (accept_errors_logged_ == 0 || now - accept_error_logged_at_ >= kAcceptErrorLogEvery) {
    spdlog::warn("accept failed: {} ({} failure(s) since the last report; backing off, unfinished handshakes are "
                 "closed to make room)",
                 ec.message(), accept_errors_ - accept_errors_logged_);
    accept_errors_logged_ = accept_errors_;
    accept_error_logged_at_ = now;
  }
  const bool out_of_process_fds = ec == asio::error::no_descriptors;  // EMFILE: this process's limit
  const bool out_of_fds = out_of_process_fds || ec.value() == ENFILE || ec.value() == ENOBUFS || ec.value() == ENOMEM;
  // Only when someone waits in the backlog (Linux reports EMFILE with
  // nobody waiting too): then a descriptor held by a connection that never
  // said hello is worth less than one for the newcomer, perhaps the
  // operator. Connections younger than kEvictMinAge are spared, so an
  // operator who has just connected is not closed before its hello is read.
  if (out_of_fds && backlog_waiting()) {
    if (out_of_process_fds && sessions_.evict_oldest_unauthenticated(kEvictMinAge)) {
      accept();
      return;
    }
    // Nothing to evict: the reserve descriptor makes room to take the
    // oldest waiting connection off the backlog and close it, so the
    // backlog moves instead of stalling.
    if (reserve_fd_ >= 0) {
      ::close(reserve_fd_);
      reserve_fd_ = -1;
      boost::system::error_code e2;
      asio::ip::tcp::socket shed(io_);
      acceptor_.accept(shed, e2);  // non-blocking acceptor: would_block when the connection went
      if (!e2) shed.close(e2);
      reserve_fd_ = open_reserve_fd();
    }
  }
  accept_backoff_ = std::clamp(accept_backoff_ * 2, kAcceptBackoffMin, kAcceptBackoffMax);
  accept_timer_.expires_after(accept_backoff_);
  accept_timer_.async_wait([this](const boost::system::error_code& e) {
    if (!e && !shutting_down_) accept();
  });
}

bool Server::backlog_waiting() {
  pollfd p{acceptor_.native_handle(), POLLIN, 0};
  return ::poll(&p, 1, 0) > 0 && (p.revents & POLLIN) != 0;
}

void Server::read_wake() {
  wake_.async_read_some(asio::buffer(&wake_buffer_, sizeof wake_buffer_),
                        [this](const boost::system::error_code& ec, std::size_t) {
                          if (ec) return;
                          on_wake();
                          read_wake();
                        });
}

void Server::on_closed(std::uint64_t id) {
  auto gone = sessions_.remove(id);
  if (!gone) return;
  if (!gone->name().empty()) {
    spdlog::info("client {} ({}, {}) disconnected", id, gone->name(), gone->peer());
  }
  if (auto change = lease_.disconnected(id)) apply(*change);
  if (shutting_down_ && sessions_.empty() && shutdown_done_) {
    auto done = std::move(shutdown_done_);
    shutdown_done_ = nullptr;
    if (shutdown_timer_) shutdown_timer_->cancel();
    done();
  }
}

std::optional<proto::OperatorInfo> Server::holder_info() const {
  if (ros2_.id != 0 && lease_.held_by(ros2_.id)) return proto::OperatorInfo{ros2_.id, ros2_.name};
  const auto s = sessions_.find(lease_.holder());
  if (!s) return std::nullopt;
  return proto::OperatorInfo{s->id(), s->name()};
}

void Server::apply(const LeaseChange& change) {
  const std::uint64_t epoch = board_.set_lease(change.holder);
  if (auto holder = sessions_.find(change.holder)) holder->await_lease_epoch(epoch);
  if (change.previous != 0 && change.previous != change.holder) {
    if (auto old = sessions_.find(change.previous)) {
      old->demote();
      if (change.reason == LeaseReason::taken_over) {
        old->send_json(proto::to_json(proto::LeaseLostEvent{"taken_over", holder_info()}));
      } else if (change.reason == LeaseReason::timed_out) {
        old->send_json(proto::to_json(proto::LeaseLostEvent{"timed_out", std::nullopt}));
      }
    }
  }
  watch_holder();
  broadcast(proto::to_json(proto::LeaseEvent{holder_info(), to_string(change.reason)}));
  spdlog::info("operator lease: {} ({})",
               change.holder == 0 ? std::string("none") : "client " + std::to_string(change.holder),
               to_string(change.reason));
}

void Server::broadcast(const Json& message) {
  if (watchers_ != nullptr) watchers_->event(message);  // a copy posted to the watchers' thread
  sessions_.broadcast(std::make_shared<const std::string>(proto::encode(message)));
}

const std::string& Server::token_for(proto::Role role) const {
  return role == proto::Role::control ? config_.auth.control_token : config_.auth.monitor_token;
}

Json Server::status_object() const {
  const auto counts = sessions_.counts();
  const Snapshot& n = snap_;
  return Json{{"server", common::program_version("obms")},
              {"mode", n.mode.view()},
              {"learning", n.learning},
              {"operator", proto::to_json(holder_info())},
              {"units", n.units},
              {"estop", n.safety == SafetyState::estop || n.frame.estop},
              {"fault", n.fault.empty() ? Json(nullptr) : Json(n.fault.view())},
              {"tick", n.tick},
              {"t", common::to_seconds(n.t)},
              {"clock", to_string(config_.control.clock)},
              {"lockstep", n.lockstep_client != 0},
              {"deadman", n.deadman},
              {"neutral_required", n.neutral_required},
              {"teaching", teaching_json(n)},
              {"battery", [&] {
                 const auto b = battery_info_of(n.power);
                 return b ? proto::to_json(*b) : Json(nullptr);
               }()},
              {"clients", Json{{"control", counts.control},
                               {"monitor", counts.monitor},
                               {"unauthenticated", sessions_.unauthenticated()},
                               {"evicted", sessions_.evicted()}}},
              // The same object as model_info's (obms/net/reply_encoder.hpp).
              {"model", model_json(model_summary(n), reply_context_)},
              {"session", n.session_id != 0 ? Json(n.session_id) : Json(nullptr)},
              {"episode", open_episode_json(n.episode)},
              {"episodes", episode_counts_json(n.episodes)},
              {"store", store_status_ ? store_status_json(store_status_()) : Json(nullptr)},
              {"mqtt", mqtt_ != nullptr ? mqtt_->status_json() : Json(nullptr)},
              {"loop", loop_status_ ? loop_status_() : Json(nullptr)}};
}

void Server::handle_request(const std::shared_ptr<Session>& s, const proto::Message& m) {
  Routed routed = router_.route(m, Asker{s->role(), lease_.held_by(s->id()), s->name()});
  // In the order sent (PROTOCOL.md section 2): what the io thread would
  // answer at once, a refusal included, waits while the same client's
  // earlier requests are still being carried out; it is routed again then
  // (the lease may have changed meanwhile). Commands queue behind them on
  // the blackboard in order anyway.
  if (s->busy() && !std::holds_alternative<Command>(routed)) {
    s->hold(m);
    return;
  }
  if (auto* refused = std::get_if<RouteError>(&routed)) {
    s->send_json(proto::make_error(m.id, refused->code, refused->message));
    return;
  }
  if (auto* io = std::get_if<IoRequest>(&routed)) {
    std::visit([&](const auto& r) { answer(*s, m, r); }, *io);
    return;
  }
  // Everything else runs on the control thread, as a typed command.
  LoopRequest r;
  r.client_id = s->id();
  r.lease_holder = lease_.held_by(s->id());
  r.id = m.id;
  r.command = std::move(std::get<Command>(routed));
  s->loop_posted();  // pending until the control loop answers (back-pressure, ordering: obms/net/session.hpp)
  board_.push_request(std::move(r));
}

void Server::answer(Session& s, const proto::Message& m, const PingRequest& r) {
  if (!accept_transit(s, m, r.sent_ms)) return;
  if (m.id) s.send_json(proto::make_reply(*m.id, Json{{"t", common::to_seconds(clock_.now())}}));
}

void Server::answer(Session& s, const proto::Message& m, const StatusRequest&) {
  board_.latest(snap_);
  if (m.id) s.send_json(proto::make_reply(*m.id, status_object()));
}

void Server::answer(Session& s, const proto::Message& m, const SubscribeRequest& r) {
  s.subscribe(std::min(r.rate_hz, config_.control.rate_hz));
  if (m.id) s.send_json(proto::make_reply(*m.id, Json{{"rate_hz", s.rate_hz()}}));
}

void Server::answer(Session& s, const proto::Message& m, const ReleaseRequest&) {
  if (auto change = lease_.release(s.id())) apply(*change);
  s.demote();
  if (m.id) s.send_json(proto::make_reply(*m.id, Json::object()));
}

void Server::answer(Session& s, const proto::Message& m, const StepRequest& r) {
  auto error = [&](std::string_view code, std::string_view message) { s.send_json(proto::make_error(m.id, code, message)); };
  board_.latest(snap_);
  if (config_.control.clock != ClockKind::lockstep) {
    return error(proto::code::not_lockstep, "step needs the lock-step clock (obms --clock lockstep)");
  }
  if (r.tick > snap_.tick) {
    return error(proto::code::bad_tick, "step.tick " + std::to_string(r.tick) + " is ahead of the current tick " +
                                            std::to_string(snap_.tick));
  }
  board_.ack_tick(s.id(), r.tick);
  // What this client sends next waits until the tick runs: a drive after
  // the step is for the tick after it, deterministically.
  if (snap_.lockstep_client == s.id() && r.tick == snap_.tick) s.await_tick(r.tick + 1);
  if (m.id) s.send_json(proto::make_reply(*m.id, Json{{"tick", r.tick}}));
}

void Server::answer(Session& s, const proto::Message& m, const DriveRequest& r) {
  auto error = [&](std::string_view code, std::string_view message) { s.send_json(proto::make_error(m.id, code, message)); };
  if (!accept_transit(s, m, r.sent_ms)) return;  // late: dropped before it can reach the wheels
  hal::WheelCommand cmd{r.left_rad_s, r.right_rad_s};
  if (r.body) {
    const auto wheels = common::diff_drive::wheel_speeds({r.left_rad_s, r.right_rad_s},
                                                         {info_.robot.wheel_radius_m, info_.robot.wheel_base_m});
    cmd = {wheels[0], wheels[1]};
  }
  board_.latest(snap_);
  if (snap_.mode_flags.drive_policy == DrivePolicy::none) {
    return error(proto::code::wrong_mode, "drive is not accepted in mode " + std::string(snap_.mode.view()) +
                                              " (set_mode teleop or autonomous first)");
  }
  const double eps = config_.safety.neutral_rad_s;
  const bool neutral = std::fabs(cmd.left_rad_s) <= eps && std::fabs(cmd.right_rad_s) <= eps;
  switch (board_.post_drive(s.id(), r.seq, cmd, clock_.now(), neutral)) {
    case DriveVerdict::accepted:
      break;
    case DriveVerdict::stale:
      return error(proto::code::stale_command, "drive.seq " + std::to_string(r.seq) +
                                                   " is not newer than the last command of this lease: dropped");
    case DriveVerdict::not_holder:
      return error(proto::code::forbidden, "drive needs the operator lease, which this client does not hold");
    case DriveVerdict::neutral_required:
      return error(proto::code::neutral_required,
                   fmt::format("drive.seq {}: not applied: after a stop, a neutral command (both wheels within {} rad/s "
                               "of zero) must come first",
                               r.seq, eps));
  }
  if (m.id) s.send_json(proto::make_reply(*m.id, Json{{"seq", r.seq}}));
}

std::uint64_t Server::enable_web_estop() {
  web_estop_id_ = sessions_.reserve_id();
  return web_estop_id_;
}

void Server::enable_ros2_operator(std::string name) {
  ros2_.id = sessions_.reserve_id();
  ros2_.name = std::move(name);
}

void Server::refuse_ros2(const std::string& why) {
  ++ros2_.refused;
  const auto now = std::chrono::steady_clock::now();
  // A publisher at 20 Hz would otherwise write 20 lines a second.
  if (ros2_.refused_logged != 0 && now - ros2_.refusal_logged_at < std::chrono::seconds(5)) return;
  spdlog::warn("ROS 2 /cmd_vel ('{}'): twist not applied: {} ({} refused in all)", ros2_.name, why, ros2_.refused);
  ros2_.refused_logged = ros2_.refused;
  ros2_.refusal_logged_at = now;
}

void Server::on_ros2_twist(double linear_m_s, double angular_rad_s) {
  if (ros2_.id == 0 || shutting_down_) return;
  const common::Duration now = link_clock_.now();
  // A stream starts with the first twist, or the first after silence longer
  // than the deadman's: the twist a person at the keyboard or a starting
  // nav2 sends, the one that may take the lease over (PROTOCOL.md section 4).
  if (!ros2_.heard || now - ros2_.heard_at > common::from_seconds(config_.safety.deadman_s)) {
    ros2_.may_take_over = true;
  }
  ros2_.heard = true;
  ros2_.heard_at = now;
  // The bounds of a drive's body velocities (PROTOCOL.md section 7).
  if (!(std::fabs(linear_m_s) <= 1000.0 && std::fabs(angular_rad_s) <= 1000.0)) {
    return refuse_ros2(fmt::format("linear.x {} m/s, angular.z {} rad/s: each must lie in -1000 .. 1000", linear_m_s,
                                   angular_rad_s));
  }
  // Only the stream's first twist that reaches the lease may take it over.
  const bool may_take_over = std::exchange(ros2_.may_take_over, false);
  if (!lease_.held_by(ros2_.id)) {
    const std::uint64_t holder = lease_.holder();
    if (holder != 0 && !config_.ros2.allow_takeover) {
      const auto info = holder_info();
      return refuse_ros2(fmt::format("the operator lease is held by client {} ('{}') and [ros2] allow_takeover is false",
                                     holder, info ? info->name : std::string("?")));
    }
    if (holder != 0 && !may_take_over) {
      // A person took the lease while this stream ran: theirs until they
      // release it, as after a takeover of a TCP client.
      const auto info = holder_info();
      return refuse_ros2(fmt::format("the operator lease is held by client {} ('{}'), who took it during this twist "
                                     "stream: /cmd_vel may take it over again only after falling silent for more "
                                     "than [safety] deadman_s ({} s)",
                                     holder, info ? info->name : std::string("?"), config_.safety.deadman_s));
    }
    const LeaseAdmission a = lease_.admit(ros2_.id, config_.ros2.allow_takeover);
    if (!a.admitted()) return refuse_ros2(fmt::format("the operator lease is held by client {}", a.holder));
    if (a.change) apply(*a.change);
    // A person's client asks for teleop with set_mode after taking the
    // lease; a ROS 2 source has no way to, so it asks here, and only from
    // idle (never out of autonomous, estop or a fault). Twists before the
    // mode changed are refused as in any mode without drives.
    board_.latest(snap_);
    if (snap_.mode.view() == "idle") {
      if (auto c = decode_command("set_mode", Json{{"mode", "teleop"}}, DecodeContext{ros2_.name})) {
        LoopRequest r;
        r.client_id = ros2_.id;
        r.lease_holder = true;
        r.command = std::move(*c);
        board_.push_request(std::move(r));
      }
    }
  }
  const auto wheels = common::diff_drive::wheel_speeds({linear_m_s, angular_rad_s},
                                                       {info_.robot.wheel_radius_m, info_.robot.wheel_base_m});
  const hal::WheelCommand cmd{wheels[0], wheels[1]};
  board_.latest(snap_);
  if (snap_.mode_flags.drive_policy == DrivePolicy::none) {
    return refuse_ros2("mode " + std::string(snap_.mode.view()) + " does not accept drives (set_mode teleop first)");
  }
  const double eps = config_.safety.neutral_rad_s;
  const bool neutral = std::fabs(cmd.left_rad_s) <= eps && std::fabs(cmd.right_rad_s) <= eps;
  switch (board_.post_drive(ros2_.id, ++ros2_.seq, cmd, clock_.now(), neutral)) {
    case DriveVerdict::accepted:
      return;
    case DriveVerdict::stale:
    case DriveVerdict::not_holder:
      return refuse_ros2("the lease changed hands meanwhile");
    case DriveVerdict::neutral_required:
      return refuse_ros2("after a stop (a new lease, entering teleop, the deadman) a zero twist must come first");
  }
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
  if (snap_.power.level_changes != last_power_changes_) {
    last_power_changes_ = snap_.power.level_changes;
    // Every level change but the first reading of a healthy pack (absent -> ok).
    if (!(snap_.power.previous == PowerLevel::absent && snap_.power.level == PowerLevel::ok)) {
      proto::BatteryEvent e;
      if (auto b = battery_info_of(snap_.power)) e.battery = std::move(*b);
      e.battery.level = to_string(snap_.power.level);
      e.previous = to_string(snap_.power.previous);
      broadcast(proto::to_json(e));
    }
  }
  if (snap_.deadman_trips != last_deadman_trips_) {
    last_deadman_trips_ = snap_.deadman_trips;
    if (auto holder = sessions_.find(lease_.holder())) {
      holder->send_json(proto::to_json(proto::DeadmanEvent{common::to_seconds(snap_.t)}));
    }
  }
  // Every session, not only the holder: one that held the lease for an
  // epoch the control thread skipped over (two takeovers between its
  // looks) waits no longer either.
  sessions_.for_each([&](Session& s) {
    s.lease_applied(snap_.lease_epoch);
    s.tick_done(snap_.tick, snap_.lockstep_client == s.id());
  });
  for (auto& reply : board_.take_replies()) {
    if (reply.client_id == 0) {
      if (auto line = encode_reply(reply, reply_context_)) broadcast(*line);  // an event for everyone (recording)
      continue;
    }
    if (ros2_.id != 0 && reply.client_id == ros2_.id) {
      // Its set_mode teleop (on_ros2_twist): nobody to answer on DDS, so a refusal goes to the journal
      // (a success is the mode event every client gets).
      if (auto line = encode_reply(reply, reply_context_)) spdlog::info("ROS 2 /cmd_vel ('{}'): {}", ros2_.name, line->dump());
      continue;
    }
    if (web_estop_id_ != 0 && reply.client_id == web_estop_id_) {
      if (auto line = encode_reply(reply, reply_context_)) spdlog::warn("web monitor e-stop: {}", line->dump());
      continue;
    }
    auto s = sessions_.find(reply.client_id);
    if (!s) continue;
    if (auto line = encode_reply(reply, reply_context_)) s->send_json(*line);
    s->loop_answered();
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
  sessions_.for_each([&](Session& s) {
    if (!s.ready()) return;
    const bool lockstepper = snap_.lockstep_client == s.id();
    if (!s.telemetry_due(t_s, lockstepper)) return;
    if (prefix.empty()) {
      prefix = encode_telemetry_prefix(telemetry);
      common_line = std::make_shared<const std::string>(prefix + ",\"dropped\":0}\n");
    }
    if (s.dropped() == 0) {
      s.send(common_line, !lockstepper);
    } else {
      s.send(std::make_shared<const std::string>(prefix + ",\"dropped\":" + std::to_string(s.dropped()) + "}\n"),
             !lockstepper);
    }
  });
}

void Server::shutdown(std::string reason, std::function<void()> done) {
  shutting_down_ = true;
  boost::system::error_code ec;
  acceptor_.close(ec);
  accept_timer_.cancel();
  on_wake();  // last replies and the final mode change go out first
  broadcast(proto::to_json(proto::ShutdownEvent{reason}));
  shutdown_done_ = std::move(done);
  for (auto& s : sessions_.all()) s->close_after_flush();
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
    for (auto& s : sessions_.all()) s->close_now();
  });
}

}  // namespace obms
