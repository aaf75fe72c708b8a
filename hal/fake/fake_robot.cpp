#include "hal/fake/fake_robot.hpp"

namespace hal {

FakeRobot::FakeRobot(RobotDescription description) : description_(std::move(description)) {
  next_frame.sonar_count = description_.sonars.size();
  for (std::size_t i = 0; i < next_frame.sonar_count && i < kMaxSonars; ++i) {
    next_frame.sonar_range_m[i] = description_.sonars[i].max_range_m;
  }
  writes_.reserve(1024);
}

Status FakeRobot::read(common::Duration now, SensorFrame& out) noexcept {
  if (inject_status == Status::deactivate) return deactivate_after_fault();
  if (inject_status != Status::ok) return inject_status;
  out = next_frame;
  out.t = now;
  out.estop = out.estop || estop_;
  return Status::ok;
}

Status FakeRobot::write(const WheelCommand& cmd) noexcept {
  if (inject_status == Status::deactivate) return deactivate_after_fault();
  if (inject_status != Status::ok) return inject_status;
  if (state() != State::active) return Status::error;
  // A latched emergency stop means no motor power: the board sees zero.
  writes_.push_back(estop_ ? WheelCommand{} : cmd);
  return Status::ok;
}

Status FakeRobot::emergency_stop() noexcept {
  estop_ = true;
  return Status::ok;
}

Status FakeRobot::reset_emergency_stop() noexcept {
  estop_ = false;
  return Status::ok;
}

WheelCommand FakeRobot::last_command() const noexcept {
  return writes_.empty() ? WheelCommand{} : writes_.back();
}

common::Result<void> FakeRobot::on_configure() {
  if (configure_error) return *configure_error;
  return {};
}

common::Result<void> FakeRobot::on_activate() { return {}; }

common::Result<void> FakeRobot::on_deactivate() {
  writes_.push_back(WheelCommand{});
  return {};
}

}  // namespace hal
