#include "rcss/command_scheduler.hpp"

namespace rcss {

std::optional<WheelCommand> CommandScheduler::poll(common::Duration now, const WheelCommand& desired) noexcept {
  bool send = false;
  if (!sent_any_) {
    send = true;
  } else if (desired == last_) {
    send = now - last_time_ >= settings_.resend_period;
  } else if (desired.is_zero()) {
    send = true;  // stopping never waits for the rate limit
  } else {
    send = now - last_time_ >= settings_.min_interval;
  }
  if (!send) {
    pending_ = !(desired == last_);
    return std::nullopt;
  }
  sent_any_ = true;
  pending_ = false;
  last_ = desired;
  last_time_ = now;
  return desired;
}

common::Duration CommandScheduler::next_due() const noexcept {
  if (!sent_any_) return common::Duration{0};
  return last_time_ + (pending_ ? settings_.min_interval : settings_.resend_period);
}

}  // namespace rcss
