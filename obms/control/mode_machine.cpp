#include "obms/control/mode_machine.hpp"

#include <spdlog/spdlog.h>

#include <stdexcept>

namespace obms {

ModeMachine::ModeMachine(ModeRegistry& modes) : modes_(modes), idle_(modes.idle()), mode_(idle_) {
  if (idle_ == nullptr) throw std::invalid_argument("the mode registry has no idle mode");
  previous_ = std::string(idle_->name());
}

std::string_view ModeMachine::name() const noexcept {
  if (safety_ != SafetyState::normal) return to_string(safety_);
  return mode_->name();
}

ModeFlags ModeMachine::flags() const noexcept {
  if (safety_ != SafetyState::normal) return {};
  return ModeFlags{mode_->drive_policy(), mode_->moves(), mode_->needs_operator()};
}

void ModeMachine::record(std::string_view before, ModeReason reason, bool warn) {
  const std::string_view after = name();
  if (before == after) return;
  previous_ = std::string(before);
  reason_ = reason;
  ++changes_;
  if (warn) {
    spdlog::warn("mode {} -> {} ({})", before, after, to_string(reason));
  } else {
    spdlog::info("mode {} -> {} ({})", before, after, to_string(reason));
  }
  if (callback_) callback_(after);
}

void ModeMachine::switch_to(Mode& next, ModeReason reason) {
  const std::string before(name());
  if (mode_ != &next) mode_->exit(reason);
  mode_ = &next;
  record(before, reason, false);
}

void ModeMachine::stop(SafetyState state, ModeReason reason) {
  const std::string before(name());
  mode_->exit(reason);
  mode_ = idle_;
  safety_ = state;
  record(before, reason, true);
}

void ModeMachine::clear() {
  const std::string before(name());
  safety_ = SafetyState::normal;
  mode_ = idle_;
  record(before, ModeReason::reset, false);
}

}  // namespace obms
