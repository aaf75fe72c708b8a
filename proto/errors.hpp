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

/// The one list of codes, in PROTOCOL.md's table order. Everything below
/// (the enum, kAllErrorCodes, to_string, the proto::code constants in
/// protocol.hpp) is generated from it, so the lists cannot drift apart.
#define PROTO_ERROR_CODES(X)                                                                  \
  X(bad_json) X(bad_message) X(unknown_type) X(missing_field) X(bad_field) X(line_too_long)     \
  X(not_ready) X(bad_version) X(auth_failed) X(handshake_timeout) X(lease_held)                 \
  X(too_many_clients) X(shutting_down) X(send_queue_overflow) X(forbidden) X(illegal_transition) \
  X(wrong_mode) X(stale_command) X(late_command) X(neutral_required) X(no_model) X(bumper_pressed) X(hal_fault) \
  X(not_simulated) X(not_lockstep) X(bad_tick) X(model_io) X(bad_model) X(no_samples) X(ill_conditioned)   \
  X(no_store) X(no_session) X(store_fault) X(busy) X(retrain_failed)                                      \
  X(battery_low)                                                                                         \
  X(internal)

/// Every `error.code` a server may send.
enum class ErrorCode : std::uint8_t {
#define PROTO_ERROR_ENUMERATOR(name) name,
  PROTO_ERROR_CODES(PROTO_ERROR_ENUMERATOR)
#undef PROTO_ERROR_ENUMERATOR
};

/// Every enumerator once, in declaration order (for lookups and tests).
inline constexpr std::array kAllErrorCodes = {
#define PROTO_ERROR_LISTED(name) ErrorCode::name,
    PROTO_ERROR_CODES(PROTO_ERROR_LISTED)
#undef PROTO_ERROR_LISTED
};

/// The code as it is written on the wire: the enumerator's name. constexpr
/// so that the `proto::code::` string constants (protocol.hpp) are derived from it.
[[nodiscard]] constexpr std::string_view to_string(ErrorCode code) noexcept {
  switch (code) {
#define PROTO_ERROR_CASE(name) \
  case ErrorCode::name:        \
    return #name;
    PROTO_ERROR_CODES(PROTO_ERROR_CASE)
#undef PROTO_ERROR_CASE
  }
  return "internal";  // not reached: every enumerator has a case (-Wswitch)
}

/// The enumerator whose wire string is `wire`; nullopt for anything else
/// (a newer server's code, or the client library's own codes such as
/// `timeout`, which are never sent).
/// Header-only (constexpr) so every target that compiles proto's sources
/// directly, such as the fuzzer, gets it without another source file.
[[nodiscard]] constexpr std::optional<ErrorCode> error_code_from_string(std::string_view wire) noexcept {
  // A linear scan over 37 short strings: errors are rare, and a lookup built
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
