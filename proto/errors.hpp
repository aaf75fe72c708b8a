#pragma once
// The error codes the daemon sends (PROTOCOL.md section 2, "Error codes"):
// one enum shared by the server that sends them and every client that
// matches on them, so a code cannot be misspelt on one side only. The wire
// string of each enumerator is its name; tests/proto/test_errors.cpp checks
// that PROTOCOL.md's table lists exactly these codes.

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace proto {

/// Every `error.code` a server may send, in PROTOCOL.md's table order.
enum class ErrorCode : std::uint8_t {
  bad_json,
  bad_message,
  unknown_type,
  missing_field,
  bad_field,
  line_too_long,
  not_ready,
  bad_version,
  auth_failed,
  handshake_timeout,
  lease_held,
  too_many_clients,
  shutting_down,
  send_queue_overflow,
  forbidden,
  illegal_transition,
  wrong_mode,
  stale_command,
  no_model,
  bumper_pressed,
  hal_fault,
  not_simulated,
  not_lockstep,
  bad_tick,
  model_io,
  bad_model,
  no_samples,
  ill_conditioned,
  no_store,
  no_session,
  store_fault,
  busy,
  retrain_failed,
  internal,
};

/// Every enumerator once, in declaration order (for lookups and tests).
inline constexpr std::array<ErrorCode, 34> kAllErrorCodes = {
    ErrorCode::bad_json,          ErrorCode::bad_message,        ErrorCode::unknown_type,
    ErrorCode::missing_field,     ErrorCode::bad_field,          ErrorCode::line_too_long,
    ErrorCode::not_ready,         ErrorCode::bad_version,        ErrorCode::auth_failed,
    ErrorCode::handshake_timeout, ErrorCode::lease_held,         ErrorCode::too_many_clients,
    ErrorCode::shutting_down,     ErrorCode::send_queue_overflow, ErrorCode::forbidden,
    ErrorCode::illegal_transition, ErrorCode::wrong_mode,        ErrorCode::stale_command,
    ErrorCode::no_model,          ErrorCode::bumper_pressed,     ErrorCode::hal_fault,
    ErrorCode::not_simulated,     ErrorCode::not_lockstep,       ErrorCode::bad_tick,
    ErrorCode::model_io,          ErrorCode::bad_model,          ErrorCode::no_samples,
    ErrorCode::ill_conditioned,   ErrorCode::no_store,           ErrorCode::no_session,
    ErrorCode::store_fault,       ErrorCode::busy,               ErrorCode::retrain_failed,
    ErrorCode::internal,
};
static_assert(static_cast<std::size_t>(ErrorCode::internal) + 1 == kAllErrorCodes.size(),
              "kAllErrorCodes must list every ErrorCode");

/// The code as it is written on the wire. constexpr so that the
/// `proto::code::` string constants (protocol.hpp) are derived from it.
[[nodiscard]] constexpr std::string_view to_string(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::bad_json: return "bad_json";
    case ErrorCode::bad_message: return "bad_message";
    case ErrorCode::unknown_type: return "unknown_type";
    case ErrorCode::missing_field: return "missing_field";
    case ErrorCode::bad_field: return "bad_field";
    case ErrorCode::line_too_long: return "line_too_long";
    case ErrorCode::not_ready: return "not_ready";
    case ErrorCode::bad_version: return "bad_version";
    case ErrorCode::auth_failed: return "auth_failed";
    case ErrorCode::handshake_timeout: return "handshake_timeout";
    case ErrorCode::lease_held: return "lease_held";
    case ErrorCode::too_many_clients: return "too_many_clients";
    case ErrorCode::shutting_down: return "shutting_down";
    case ErrorCode::send_queue_overflow: return "send_queue_overflow";
    case ErrorCode::forbidden: return "forbidden";
    case ErrorCode::illegal_transition: return "illegal_transition";
    case ErrorCode::wrong_mode: return "wrong_mode";
    case ErrorCode::stale_command: return "stale_command";
    case ErrorCode::no_model: return "no_model";
    case ErrorCode::bumper_pressed: return "bumper_pressed";
    case ErrorCode::hal_fault: return "hal_fault";
    case ErrorCode::not_simulated: return "not_simulated";
    case ErrorCode::not_lockstep: return "not_lockstep";
    case ErrorCode::bad_tick: return "bad_tick";
    case ErrorCode::model_io: return "model_io";
    case ErrorCode::bad_model: return "bad_model";
    case ErrorCode::no_samples: return "no_samples";
    case ErrorCode::ill_conditioned: return "ill_conditioned";
    case ErrorCode::no_store: return "no_store";
    case ErrorCode::no_session: return "no_session";
    case ErrorCode::store_fault: return "store_fault";
    case ErrorCode::busy: return "busy";
    case ErrorCode::retrain_failed: return "retrain_failed";
    case ErrorCode::internal: return "internal";
  }
  return "internal";  // not reached: every enumerator has a case (-Wswitch)
}

/// The enumerator whose wire string is `wire`; nullopt for anything else
/// (a newer server's code, or the client library's own codes such as
/// `timeout`, which are never sent).
/// Header-only (constexpr) so every target that compiles proto's sources
/// directly, such as the fuzzer, gets it without another source file.
[[nodiscard]] constexpr std::optional<ErrorCode> error_code_from_string(std::string_view wire) noexcept {
  // A linear scan over 34 short strings: errors are rare, and a lookup built
  // on to_string() cannot disagree with it.
  for (const ErrorCode c : kAllErrorCodes) {
    if (to_string(c) == wire) return c;
  }
  return std::nullopt;
}

/// True when the server always closes the connection after sending this
/// code (PROTOCOL.md's "connection" column). `bad_field` and
/// `missing_field` also close it when they answer `hello` (section 3); that
/// depends on the phase, not the code, so they count as surviving here.
[[nodiscard]] constexpr bool closes_connection(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::line_too_long:
    case ErrorCode::bad_version:
    case ErrorCode::auth_failed:
    case ErrorCode::handshake_timeout:
    case ErrorCode::lease_held:
    case ErrorCode::too_many_clients:
    case ErrorCode::shutting_down:
    case ErrorCode::send_queue_overflow:
      return true;
    default:
      return false;
  }
}

}  // namespace proto
