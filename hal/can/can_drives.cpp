#include "hal/can/can_drives.hpp"

#include <chrono>

namespace hal::can {

namespace {
common::Duration steady_now() noexcept {
  return std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now().time_since_epoch());
}
}  // namespace

int DrivePairState::index_of(std::uint8_t node) const noexcept {
  if (node == nodes_[0]) return 0;
  if (node == nodes_[1]) return 1;
  return -1;
}

void DrivePairState::on_frame(const can_frame& f, common::Duration t) noexcept {
  if (auto fb = parse_feedback(f)) {
    const int i = index_of(fb->node);
    if (i < 0) return;
    const auto k = static_cast<std::size_t>(i);
    if (have_feedback[k]) {
      ticks[k] += static_cast<std::int32_t>(static_cast<std::uint32_t>(fb->ticks) - static_cast<std::uint32_t>(last_raw_[k]));
    }
    last_raw_[k] = fb->ticks;
    speed_rad_s[k] = fb->speed_rad_s;
    state[k] = fb->state;
    fault_bits[k] = fb->fault_bits;
    last_feedback[k] = t;
    have_feedback[k] = true;
  } else if (auto hb = parse_heartbeat(f)) {
    const int i = index_of(hb->node);
    if (i >= 0) state[static_cast<std::size_t>(i)] = hb->state;
  } else if (auto v = parse_version_reply(f)) {
    const int i = index_of(v->node);
    if (i >= 0) version[static_cast<std::size_t>(i)] = *v;
  } else if (auto e = parse_emergency(f)) {
    const int i = index_of(e->node);
    if (i >= 0) fault_bits[static_cast<std::size_t>(i)] = e->fault_bits;
  }
}

bool DrivePairState::fresh(common::Duration now, common::Duration timeout) const noexcept {
  for (std::size_t i = 0; i < 2; ++i) {
    if (!have_feedback[i] || now - last_feedback[i] > timeout) return false;
  }
  return true;
}

CanDrives::CanDrives(CanDrivesConfig config, Opener opener)
    : config_(std::move(config)), opener_(std::move(opener)), state_(config_.left_node, config_.right_node) {
  if (!opener_) opener_ = [iface = config_.interface] { return CanSocket::open(iface); };
}

bool CanDrives::send(const can_frame& f) noexcept {
  std::lock_guard lock(socket_mutex_);
  return socket_.send(f);
}

void CanDrives::shutdown() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(socket_mutex_);
  socket_ = CanSocket();
}

common::Result<void> CanDrives::configure() {
  for (std::uint8_t n : {config_.left_node, config_.right_node}) {
    if (n < 1 || n > 127) {
      return common::fail("bad_config", name() + ": node id " + std::to_string(n) + " out of range 1..127");
    }
  }
  if (config_.left_node == config_.right_node) {
    return common::fail("bad_config", name() + ": left_node and right_node are both " + std::to_string(config_.left_node));
  }
  auto opened = opener_();
  if (!opened) return std::move(opened).error();
  {
    std::lock_guard lock(socket_mutex_);
    socket_ = std::move(opened.value());
  }
  {
    std::lock_guard lock(mutex_);
    state_ = DrivePairState(config_.left_node, config_.right_node);
  }
  // Version check before the reader thread runs: this thread reads replies.
  send(make_nmt(NmtCommand::pre_operational, 0));
  std::array<std::uint8_t, 2> nodes{config_.left_node, config_.right_node};
  for (std::size_t i = 0; i < 2; ++i) {
    const auto deadline = std::chrono::steady_clock::now() + config_.version_timeout;
    auto next_request = std::chrono::steady_clock::now();
    bool answered = false;
    while (!answered && std::chrono::steady_clock::now() < deadline) {
      if (std::chrono::steady_clock::now() >= next_request) {
        send(make_version_request(nodes[i]));
        next_request += std::chrono::milliseconds(100);
      }
      bool failed = false;
      auto f = socket_.receive(10, failed);
      if (failed) {
        shutdown();
        return common::fail("io", name() + ": the CAN socket failed during the version check");
      }
      if (!f) continue;
      std::lock_guard lock(mutex_);
      state_.on_frame(*f, steady_now());
      answered = state_.version[i].has_value();
    }
    if (!answered) {
      shutdown();
      return common::fail("no_reply", name() + ": drive node " + std::to_string(nodes[i]) +
                                          " did not answer the version request within " +
                                          std::to_string(config_.version_timeout.count()) +
                                          " ms (powered? right node id and bitrate?)");
    }
    const std::uint8_t v = state_.version[i]->protocol_version;
    if (v != kCanProtocolVersion) {
      shutdown();
      return common::fail("protocol_version", name() + ": drive node " + std::to_string(nodes[i]) +
                                                  " speaks CAN protocol version " + std::to_string(v) + ", obms speaks " +
                                                  std::to_string(kCanProtocolVersion));
    }
  }
  stop_.store(false);
  socket_failed_.store(false);
  thread_ = std::thread([this] { run(); });
  health_.restart(steady_now());
  return {};
}

void CanDrives::run() noexcept {
  while (!stop_.load()) {
    bool failed = false;
    auto f = socket_.receive(20, failed);
    if (failed) {
      socket_failed_.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (!f) continue;
    const canid_t id = f->can_id & CAN_SFF_MASK;
    const bool ours = parse_feedback(*f) || parse_heartbeat(*f) || parse_version_reply(*f) || parse_emergency(*f);
    if (!ours) {
      // Setpoints and NMT of other hosts are normal bus traffic; anything
      // addressed as drive output that fails to parse is a bad frame.
      if (id >= kFeedbackBase && id < kFeedbackBase + 0x80) bad_frames_.fetch_add(1);
      continue;
    }
    std::lock_guard lock(mutex_);
    state_.on_frame(*f, steady_now());
  }
}

common::Result<void> CanDrives::activate() {
  const bool sent = send(make_setpoint(config_.left_node, 0.0)) && send(make_setpoint(config_.right_node, 0.0)) &&
                    send(make_nmt(NmtCommand::start, 0));
  if (!sent) return common::fail("io", name() + ": cannot send on the CAN socket");
  active_ = true;
  powered_ = true;
  return {};
}

common::Result<void> CanDrives::deactivate() {
  active_ = false;
  powered_ = false;
  const bool sent = send(make_setpoint(config_.left_node, 0.0)) && send(make_setpoint(config_.right_node, 0.0)) &&
                    send(make_nmt(NmtCommand::stop, 0));
  if (!sent) return common::fail("io", name() + ": stop not sent; the drives' watchdog stops them within 200 ms");
  return {};
}

Status CanDrives::read(common::Duration /*now*/, SensorFrame& out) noexcept {
  bool ok = false;
  {
    std::lock_guard lock(mutex_);
    out.encoder_ticks = state_.ticks;
    out.wheel_speed_rad_s = state_.speed_rad_s;
    ok = !socket_failed_.load() && state_.fresh(steady_now(), config_.silence_timeout);
    if (powered_) {
      // An active robot needs both drives operational and free of faults
      // other than a watchdog trip (which the next setpoint clears).
      for (std::size_t i = 0; i < 2; ++i) {
        ok = ok && state_.state[i] == NodeState::operational && (state_.fault_bits[i] & ~kFaultWatchdog) == 0;
      }
    }
  }
  // A drive that answers but is faulted counts as a silence too: either way
  // the wheels are not under control.
  health_.record(ok, ok, bad_frames_.load());
  return ok ? Status::ok : Status::error;
}

Status CanDrives::write(const WheelCommand& cmd) noexcept {
  if (!powered_) return Status::error;
  const bool sent = send(make_setpoint(config_.left_node, cmd.left_rad_s)) &&
                    send(make_setpoint(config_.right_node, cmd.right_rad_s));
  return sent && health_.ok() ? Status::ok : Status::error;
}

Status CanDrives::emergency_stop() noexcept {
  powered_ = false;
  const bool sent = send(make_setpoint(config_.left_node, 0.0)) && send(make_setpoint(config_.right_node, 0.0)) &&
                    send(make_nmt(NmtCommand::stop, 0));
  return sent ? Status::ok : Status::error;
}

Status CanDrives::reset_emergency_stop() noexcept {
  if (!active_) return Status::ok;
  const bool sent = send(make_setpoint(config_.left_node, 0.0)) && send(make_setpoint(config_.right_node, 0.0)) &&
                    send(make_nmt(NmtCommand::start, 0));
  powered_ = sent;
  return sent ? Status::ok : Status::error;
}

}  // namespace hal::can
