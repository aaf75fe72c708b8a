#pragma once
// Constants of the obms wire protocol (proto/PROTOCOL.md is the spec).

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>

namespace proto {

/// The protocol version this library speaks.
inline constexpr std::int64_t kVersion = 1;
/// Default maximum line length [bytes], the newline not counted.
inline constexpr std::size_t kDefaultMaxLineBytes = 65536;
/// Largest integer a JSON number carries exactly (ids, seq, ticks).
inline constexpr std::uint64_t kMaxJsonInteger = (std::uint64_t{1} << 53) - 1;
/// Prefix of the data signed in the challenge-response (PROTOCOL.md section 3).
inline constexpr std::string_view kAuthPrefix = "obms-auth-v1|";

/// Error codes (PROTOCOL.md section 2).
namespace code {
inline constexpr std::string_view bad_json = "bad_json";
inline constexpr std::string_view bad_message = "bad_message";
inline constexpr std::string_view unknown_type = "unknown_type";
inline constexpr std::string_view missing_field = "missing_field";
inline constexpr std::string_view bad_field = "bad_field";
inline constexpr std::string_view line_too_long = "line_too_long";
inline constexpr std::string_view not_ready = "not_ready";
inline constexpr std::string_view bad_version = "bad_version";
inline constexpr std::string_view auth_failed = "auth_failed";
inline constexpr std::string_view handshake_timeout = "handshake_timeout";
inline constexpr std::string_view lease_held = "lease_held";
inline constexpr std::string_view forbidden = "forbidden";
inline constexpr std::string_view illegal_transition = "illegal_transition";
inline constexpr std::string_view wrong_mode = "wrong_mode";
inline constexpr std::string_view stale_command = "stale_command";
inline constexpr std::string_view no_model = "no_model";
inline constexpr std::string_view bumper_pressed = "bumper_pressed";
inline constexpr std::string_view hal_fault = "hal_fault";
inline constexpr std::string_view not_simulated = "not_simulated";
inline constexpr std::string_view not_lockstep = "not_lockstep";
inline constexpr std::string_view bad_tick = "bad_tick";
inline constexpr std::string_view model_io = "model_io";
inline constexpr std::string_view bad_model = "bad_model";
inline constexpr std::string_view send_queue_overflow = "send_queue_overflow";
inline constexpr std::string_view shutting_down = "shutting_down";
inline constexpr std::string_view internal = "internal";
// Client-side only (never sent by a server): the library's own failures.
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
