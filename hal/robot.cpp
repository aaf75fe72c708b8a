#include "hal/robot.hpp"

namespace hal {

namespace {
common::Error wrong_state(const char* call, State have) {
  return common::fail("wrong_state", std::string(call) + "() is not allowed in state " + to_string(have));
}
}  // namespace

common::Result<void> Robot::configure() {
  if (state_ != State::unconfigured) return wrong_state("configure", state_);
  auto r = on_configure();
  if (r) state_ = State::inactive;
  return r;
}

common::Result<void> Robot::activate() {
  if (state_ != State::inactive) return wrong_state("activate", state_);
  auto r = on_activate();
  if (r) state_ = State::active;
  return r;
}

common::Result<void> Robot::deactivate() {
  if (state_ != State::active) return wrong_state("deactivate", state_);
  auto r = on_deactivate();
  // Whatever the backend said, the robot is no longer driven by us.
  state_ = State::inactive;
  return r;
}

Status Robot::deactivate_after_fault() noexcept {
  if (state_ == State::active) {
    try {
      (void)deactivate();
    } catch (...) {  // an allocation failure building an error: still inactive
      state_ = State::inactive;
    }
  }
  return Status::deactivate;
}

const char* to_string(State s) noexcept {
  switch (s) {
    case State::unconfigured: return "unconfigured";
    case State::inactive: return "inactive";
    case State::active: return "active";
  }
  return "unknown";
}

}  // namespace hal
