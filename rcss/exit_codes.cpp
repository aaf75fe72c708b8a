#include "rcss/exit_codes.hpp"

namespace rcss {

ExitCode exit_code_for(const common::Error& error) noexcept {
  const std::string_view c = error.code;
  if (c == "usage" || c == "config" || c == "terminal") return ExitCode::usage;
  if (c == "connect_failed" || c == "timeout" || c == "handshake_timeout" || c == "too_many_clients" ||
      c == "not_obms") {
    return ExitCode::connect_failed;
  }
  if (c == "auth_failed" || c == "token" || c == "bad_version") return ExitCode::auth_refused;
  if (c == "lease_held" || c == "lease_lost") return ExitCode::lease_held;
  if (c == "disconnected" || c == "shutting_down" || c == "send_queue_overflow" || c == "line_too_long") {
    return ExitCode::link_lost;
  }
  if (c == "joystick") return ExitCode::device_lost;
  if (c == "robot_stopped") return ExitCode::robot_stopped;
  if (c == "forbidden" || c == "illegal_transition" || c == "wrong_mode" || c == "no_model" ||
      c == "bumper_pressed" || c == "hal_fault" || c == "not_simulated" || c == "not_lockstep" ||
      c == "model_io" || c == "bad_model" || c == "bad_field" || c == "missing_field" ||
      c == "unknown_type" || c == "stale_command" || c == "bad_tick" || c == "no_store" || c == "no_session" ||
      c == "busy" || c == "retrain_failed" || c == "store_fault") {
    return ExitCode::refused;
  }
  return ExitCode::internal;
}

}  // namespace rcss
