#include "hal/serial/scm.hpp"

#include <cstring>
#include <limits>

namespace hal::serial {

void ScmState::on_frame(const Frame& f, common::Duration t) noexcept {
  if (auto s = parse_sonar_ranges(f)) {
    sonars = *s;
    last_data = t;
    have_data = true;
  } else if (auto a = parse_attitude(f)) {
    attitude = *a;
  } else if (auto sf = parse_safety(f)) {
    safety = *sf;
  } else if (auto st = parse_status(f)) {
    fault_bits = st->fault_bits;
  } else if (auto pw = parse_power_status(f)) {
    power = *pw;
    last_power = t;
    have_power = true;
  }
}

bool ScmState::fresh(common::Duration now, common::Duration timeout) const noexcept {
  return have_data && now - last_data <= timeout;
}

/// I2C over the SCM: one transfer in flight, matched by tag, bounded wait.
/// Called from a sensor polling thread, never from the control loop.
class SerialScm::PassThroughBus final : public i2c::Bus {
 public:
  PassThroughBus(BoardLink& link, std::string name, std::chrono::milliseconds timeout)
      : link_(link), name_(std::move(name)), timeout_(timeout) {}

  common::Result<void> transfer(std::uint8_t address, std::span<const std::uint8_t> send,
                                std::span<std::uint8_t> recv) override {
    if (send.size() > kMaxI2cBytes || recv.size() > kMaxI2cBytes || address > 0x7F) {
      return common::fail("bad_request", i2c::describe(*this, address) + ": transfer too long (max " +
                                             std::to_string(kMaxI2cBytes) + " bytes each way)");
    }
    std::unique_lock lock(mutex_);
    I2cTransfer req;
    req.tag = ++tag_;
    req.address = address;
    req.write_len = static_cast<std::uint8_t>(send.size());
    req.read_len = static_cast<std::uint8_t>(recv.size());
    if (!send.empty()) std::memcpy(req.data.data(), send.data(), send.size());
    result_.reset();
    if (!link_.send(pack(req))) return common::fail("io", i2c::describe(*this, address) + ": SCM line is down");
    const std::uint8_t want = req.tag;
    if (!cv_.wait_for(lock, timeout_, [&] { return result_ && result_->tag == want; })) {
      return common::fail("io", i2c::describe(*this, address) + ": no I2C_RESULT from the SCM within " +
                                    std::to_string(timeout_.count()) + " ms");
    }
    const I2cResult r = *result_;
    if (r.status == I2cStatus::nack) return common::fail("nack", i2c::describe(*this, address) + ": no device answered");
    if (r.status != I2cStatus::ok || r.read_len != recv.size()) {
      return common::fail("io", i2c::describe(*this, address) + ": SCM reported a bus error");
    }
    if (!recv.empty()) std::memcpy(recv.data(), r.data.data(), recv.size());
    return {};
  }
  [[nodiscard]] std::string name() const override { return name_; }

  /// Reader thread: an I2C_RESULT arrived.
  void deliver(const I2cResult& r) {
    {
      std::lock_guard lock(mutex_);
      result_ = r;
    }
    cv_.notify_all();
  }

 private:
  BoardLink& link_;
  std::string name_;
  std::chrono::milliseconds timeout_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::optional<I2cResult> result_;
  std::uint8_t tag_ = 0;
};

SerialScm::SerialScm(ScmConfig config, const RobotDescription& description, BoardLink::Opener opener)
    : config_(std::move(config)), description_(description) {
  link_ = BoardLink::on_serial(
      "scm", BoardKind::scm, config_.device, config_.baud, config_.hello_timeout, std::move(opener),
      [this](const Frame& f, common::Duration t) {
        if (auto r = parse_i2c_result(f)) {
          bus_->deliver(*r);
          return;
        }
        std::lock_guard lock(mutex_);
        state_.on_frame(f, t);
      },
      [] {});
  bus_ = std::make_unique<PassThroughBus>(*link_, "scm i2c (" + config_.device + ")", config_.i2c_timeout);
}

common::Result<void> SerialScm::configure() {
  auto r = link_->start();
  if (!r) return std::move(r).error();
  health_.restart(steady_now());
  return {};
}

Status SerialScm::read(common::Duration /*now*/, SensorFrame& out) noexcept {
  const auto t = steady_now();
  const bool up = link_->up();  // once per read: freshness and the status agree
  bool fresh = false;
  bool count_ok = true;
  std::uint16_t fault_bits = 0;
  {
    std::lock_guard lock(mutex_);
    // Right after configure() the board has one timeout to send its first data.
    const bool starting = health_.in_grace(t, config_.silence_timeout, state_.have_data);
    fresh = up && (starting || state_.fresh(t, config_.silence_timeout));
    const std::size_t n = std::min(description_.sonars.size(), kMaxSonars);
    out.sonar_count = n;
    count_ok = !state_.have_data || state_.sonars.count == n;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& spec = description_.sonars[i];
      const std::uint16_t mm = i < state_.sonars.count ? state_.sonars.range_mm[i] : kNoEcho;
      double m = mm == kNoEcho ? spec.max_range_m : mm / 1000.0;
      if (m > spec.max_range_m) m = spec.max_range_m;
      if (m < spec.min_range_m) m = spec.min_range_m;
      out.sonar_range_m[i] = m;
    }
    out.compass_heading_deg = state_.attitude.compass_heading_deg;
    out.caster_angle_deg = state_.attitude.caster_angle_deg;
    out.bumper_bits = state_.safety.bumper_bits;
    out.estop = out.estop || (state_.safety.estop_flags & kEstopLatched) != 0;
    fault_bits = state_.fault_bits;  // sonar, compass or I2C fault reported by the SCM
    // The battery: none from a board without a monitor (it never sent
    // POWER_STATUS); once it has one, a silent monitor or a value it does
    // not give is NaN, which the [power] rules show as a fault, never as 0.
    constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
    const bool power_fresh = state_.have_power && t - state_.last_power <= config_.silence_timeout;
    const PowerStatus& p = state_.power;
    out.battery.present = state_.have_power && (p.present || !power_fresh);
    out.battery.voltage_v = power_fresh ? p.voltage_v.value_or(kNaN) : kNaN;
    out.battery.current_a = power_fresh ? p.current_a.value_or(kNaN) : kNaN;
    out.battery.charge_fraction = power_fresh ? p.charge_fraction.value_or(kNaN) : kNaN;
    out.battery.temperature_c = power_fresh ? p.temperature_c : std::nullopt;
  }
  health_.record(fresh, fresh && count_ok && fault_bits == 0, link_->stats().bad_frames);
  // Configured means the line was up (HELLO answered): down now = unplugged.
  if (!up) return Status::deactivate;
  return health_.ok() ? Status::ok : Status::error;
}

Status SerialScm::emergency_stop() noexcept {
  return link_->send(pack_empty(MsgType::estop_request)) ? Status::ok : Status::error;
}

Status SerialScm::reset_emergency_stop() noexcept {
  return link_->send(pack_empty(MsgType::estop_reset)) ? Status::ok : Status::error;
}

}  // namespace hal::serial

namespace hal::serial {
i2c::Bus& SerialScm::i2c_bus() noexcept { return *bus_; }
}  // namespace hal::serial

namespace hal::serial {
SerialScm::~SerialScm() { shutdown(); }
}  // namespace hal::serial
