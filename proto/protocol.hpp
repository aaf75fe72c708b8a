#pragma once
// Constants of the obms wire protocol (proto/PROTOCOL.md is the spec).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

#include "proto/errors.hpp"

namespace proto {

/// The protocol version this library speaks.
inline constexpr std::int64_t kVersion = 1;
/// Default maximum line length [bytes], the newline not counted.
inline constexpr std::size_t kDefaultMaxLineBytes = 65536;
/// Largest integer a JSON number carries exactly (ids, seq, ticks).
inline constexpr std::uint64_t kMaxJsonInteger = (std::uint64_t{1} << 53) - 1;
/// Prefix of the data signed in the challenge-response (PROTOCOL.md section 3).
inline constexpr std::string_view kAuthPrefix = "obms-auth-v1|";

/// Error codes (PROTOCOL.md section 2) as strings, for code that builds or
/// compares common::Error codes. Derived from ErrorCode (proto/errors.hpp),
/// which is the one list; use the enum in new code.
namespace code {
inline constexpr std::string_view bad_json = to_string(ErrorCode::bad_json);
inline constexpr std::string_view bad_message = to_string(ErrorCode::bad_message);
inline constexpr std::string_view unknown_type = to_string(ErrorCode::unknown_type);
inline constexpr std::string_view missing_field = to_string(ErrorCode::missing_field);
inline constexpr std::string_view bad_field = to_string(ErrorCode::bad_field);
inline constexpr std::string_view line_too_long = to_string(ErrorCode::line_too_long);
inline constexpr std::string_view not_ready = to_string(ErrorCode::not_ready);
inline constexpr std::string_view bad_version = to_string(ErrorCode::bad_version);
inline constexpr std::string_view auth_failed = to_string(ErrorCode::auth_failed);
inline constexpr std::string_view handshake_timeout = to_string(ErrorCode::handshake_timeout);
inline constexpr std::string_view lease_held = to_string(ErrorCode::lease_held);
inline constexpr std::string_view too_many_clients = to_string(ErrorCode::too_many_clients);
inline constexpr std::string_view shutting_down = to_string(ErrorCode::shutting_down);
inline constexpr std::string_view send_queue_overflow = to_string(ErrorCode::send_queue_overflow);
inline constexpr std::string_view forbidden = to_string(ErrorCode::forbidden);
inline constexpr std::string_view illegal_transition = to_string(ErrorCode::illegal_transition);
inline constexpr std::string_view wrong_mode = to_string(ErrorCode::wrong_mode);
inline constexpr std::string_view stale_command = to_string(ErrorCode::stale_command);
inline constexpr std::string_view no_model = to_string(ErrorCode::no_model);
inline constexpr std::string_view bumper_pressed = to_string(ErrorCode::bumper_pressed);
inline constexpr std::string_view hal_fault = to_string(ErrorCode::hal_fault);
inline constexpr std::string_view not_simulated = to_string(ErrorCode::not_simulated);
inline constexpr std::string_view not_lockstep = to_string(ErrorCode::not_lockstep);
inline constexpr std::string_view bad_tick = to_string(ErrorCode::bad_tick);
inline constexpr std::string_view model_io = to_string(ErrorCode::model_io);
inline constexpr std::string_view bad_model = to_string(ErrorCode::bad_model);
inline constexpr std::string_view no_samples = to_string(ErrorCode::no_samples);
inline constexpr std::string_view ill_conditioned = to_string(ErrorCode::ill_conditioned);
inline constexpr std::string_view no_store = to_string(ErrorCode::no_store);
inline constexpr std::string_view no_session = to_string(ErrorCode::no_session);
inline constexpr std::string_view store_fault = to_string(ErrorCode::store_fault);
inline constexpr std::string_view busy = to_string(ErrorCode::busy);
inline constexpr std::string_view retrain_failed = to_string(ErrorCode::retrain_failed);
inline constexpr std::string_view internal = to_string(ErrorCode::internal);
// Client-side only (never sent by a server, so not in ErrorCode): the
// library's own failures.
inline constexpr std::string_view connect_failed = "connect_failed";
inline constexpr std::string_view timeout = "timeout";
inline constexpr std::string_view disconnected = "disconnected";
}  // namespace code

/// Client roles.
enum class Role : std::uint8_t { control, monitor };

/// "control" / "monitor".
[[nodiscard]] std::string_view to_string(Role role) noexcept;
/// Parses a role name; nullopt when unknown.
[[nodiscard]] std::optional<Role> parse_role(std::string_view name) noexcept;

}  // namespace proto
