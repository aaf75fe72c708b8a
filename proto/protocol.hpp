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
#define PROTO_ERROR_CONSTANT(name) inline constexpr std::string_view name = to_string(ErrorCode::name);
PROTO_ERROR_CODES(PROTO_ERROR_CONSTANT)
#undef PROTO_ERROR_CONSTANT
// Client-side only (never sent by a server, so not in ErrorCode): the
// library's own failures.
inline constexpr std::string_view connect_failed = "connect_failed";
inline constexpr std::string_view timeout = "timeout";
inline constexpr std::string_view disconnected = "disconnected";
/// The peer answered hello with something other than the protocol (an HTTP
/// reply, garbage, a malformed welcome) or closed before welcome.
inline constexpr std::string_view not_obms = "not_obms";
}  // namespace code

/// Client roles.
enum class Role : std::uint8_t { control, monitor };

/// "control" / "monitor".
[[nodiscard]] std::string_view to_string(Role role) noexcept;
/// Parses a role name; nullopt when unknown.
[[nodiscard]] std::optional<Role> parse_role(std::string_view name) noexcept;

}  // namespace proto
