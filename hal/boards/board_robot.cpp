#include "hal/boards/board_robot.hpp"

namespace hal::boards {

BoardRobot::BoardRobot(RobotDescription description, std::vector<std::unique_ptr<BoardPart>> parts)
    : description_(std::move(description)), parts_(std::move(parts)) {
  for (auto& p : parts_) {
    if (p->drives_wheels() && motors_ == nullptr) motors_ = p.get();
  }
}

BoardRobot::~BoardRobot() {
  if (state() == State::active) (void)on_deactivate();
  // Sensor parts may borrow a bus from an earlier part: close in reverse.
  for (auto it = parts_.rbegin(); it != parts_.rend(); ++it) (*it)->shutdown();
}

common::Result<void> BoardRobot::on_configure() {
  if (motors_ == nullptr) return common::fail("bad_config", "no board drives the wheels (need a serial_mcm or can_drives board)");
  for (std::size_t i = 0; i < parts_.size(); ++i) {
    auto r = parts_[i]->configure();
    if (!r) {
      for (std::size_t j = i + 1; j-- > 0;) parts_[j]->shutdown();
      auto e = std::move(r).error();
      return common::fail(e.code, parts_[i]->name() + ": " + e.message);
    }
  }
  estop_latched_ = false;
  return {};
}

common::Result<void> BoardRobot::on_activate() { return motors_->activate(); }

common::Result<void> BoardRobot::on_deactivate() { return motors_->deactivate(); }

Status BoardRobot::read(common::Duration now, SensorFrame& out) noexcept {
  if (state() == State::unconfigured) return Status::error;
  out = SensorFrame{};  // real boards have no ground truth
  out.t = now;
  out.sonar_count = std::min(description_.sonars.size(), kMaxSonars);
  for (std::size_t i = 0; i < out.sonar_count; ++i) out.sonar_range_m[i] = description_.sonars[i].max_range_m;
  out.extra_count = std::min(description_.extra_sensors.size(), kMaxExtraSensors);
  Status status = Status::ok;
  bool sensors_ok = true;
  bool device_lost = false;
  for (auto& p : parts_) {
    const Status s = p->read(now, out);
    if (s != Status::ok) status = Status::error;
    device_lost = device_lost || s == Status::deactivate;
    const PartHealth h = p->health();
    out.health.bad_frames += h.bad_frames;
    out.health.timeouts += h.timeouts;
    if (p.get() == motors_) {
      out.health.motor_board_ok = h.ok;
    } else {
      sensors_ok = sensors_ok && h.ok;
    }
  }
  out.health.sensor_board_ok = sensors_ok;
  board_estop_ = out.estop;
  out.estop = out.estop || estop_latched_;
  // A board that is gone cannot be driven until the owner's reset brings it
  // back with activate(): deactivate now rather than leave "active" standing.
  if (device_lost) return deactivate_after_fault();
  return status;
}

Status BoardRobot::write(const WheelCommand& cmd) noexcept {
  if (state() != State::active) return Status::error;
  // A latched stop means zero, sent explicitly (the MCM watchdog needs setpoints).
  if (estop_latched_ || board_estop_) return motors_->write(WheelCommand{});
  return motors_->write(cmd);
}

Status BoardRobot::emergency_stop() noexcept {
  estop_latched_ = true;
  Status status = Status::ok;
  for (auto& p : parts_) {
    if (p->emergency_stop() != Status::ok) status = Status::error;
  }
  return status;
}

Status BoardRobot::reset_emergency_stop() noexcept {
  Status status = Status::ok;
  for (auto& p : parts_) {
    if (p->reset_emergency_stop() != Status::ok) status = Status::error;
  }
  if (status == Status::ok) estop_latched_ = false;
  return status;
}

}  // namespace hal::boards
