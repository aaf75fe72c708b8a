#pragma once
// HMAC-SHA256 challenge-response (PROTOCOL.md section 3), with OpenSSL.

#include <string>
#include <string_view>

#include "proto/protocol.hpp"

namespace proto {

/// Lowercase hex of HMAC-SHA256(key, data).
[[nodiscard]] std::string hmac_sha256_hex(std::string_view key, std::string_view data);
/// The data a client signs: "obms-auth-v1|" + role + "|" + nonce_hex.
[[nodiscard]] std::string auth_data(Role role, std::string_view nonce_hex);
/// The hmac field of an `auth` message for this token, role and nonce.
[[nodiscard]] std::string auth_response(std::string_view token, Role role, std::string_view nonce_hex);
/// 32 random bytes from OpenSSL's CSPRNG, as 64 lowercase hex digits.
[[nodiscard]] std::string random_nonce_hex();
/// Compares two strings in time independent of where they differ.
[[nodiscard]] bool constant_time_equal(std::string_view a, std::string_view b) noexcept;

}  // namespace proto
