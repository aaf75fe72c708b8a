#include "common/text.hpp"

#include <cstdio>

namespace common {

namespace {

// One step of a UTF-8 decoder (RFC 3629, Table 3-7 of the Unicode
// standard): the sequence at `i` and its length, or length 0 when the byte
// at `i` does not start a well-formed sequence.
struct Decoded {
  std::size_t length = 0;
  std::uint32_t code = 0;
};

bool continuation(unsigned char c) noexcept { return (c & 0xC0u) == 0x80u; }

Decoded decode_at(std::string_view s, std::size_t i) noexcept {
  const auto at = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char b0 = at(i);
  if (b0 < 0x80u) return {1, b0};
  const std::size_t left = s.size() - i;
  if (b0 >= 0xC2u && b0 <= 0xDFu) {
    if (left < 2 || !continuation(at(i + 1))) return {};
    return {2, ((b0 & 0x1Fu) << 6) | (at(i + 1) & 0x3Fu)};
  }
  if (b0 >= 0xE0u && b0 <= 0xEFu) {
    if (left < 3) return {};
    const unsigned char b1 = at(i + 1);
    // E0 needs A0..BF (no overlong forms), ED needs 80..9F (no surrogates).
    const unsigned char lo = b0 == 0xE0u ? 0xA0u : 0x80u;
    const unsigned char hi = b0 == 0xEDu ? 0x9Fu : 0xBFu;
    if (b1 < lo || b1 > hi || !continuation(at(i + 2))) return {};
    return {3, ((b0 & 0x0Fu) << 12) | ((b1 & 0x3Fu) << 6) | (at(i + 2) & 0x3Fu)};
  }
  if (b0 >= 0xF0u && b0 <= 0xF4u) {
    if (left < 4) return {};
    const unsigned char b1 = at(i + 1);
    // F0 needs 90..BF (no overlong forms), F4 needs 80..8F (at most U+10FFFF).
    const unsigned char lo = b0 == 0xF0u ? 0x90u : 0x80u;
    const unsigned char hi = b0 == 0xF4u ? 0x8Fu : 0xBFu;
    if (b1 < lo || b1 > hi || !continuation(at(i + 2)) || !continuation(at(i + 3))) return {};
    return {4, ((b0 & 0x07u) << 18) | ((b1 & 0x3Fu) << 12) | ((at(i + 2) & 0x3Fu) << 6) | (at(i + 3) & 0x3Fu)};
  }
  return {};  // 80..C1 (continuation or overlong lead), F5..FF
}

bool is_control(std::uint32_t code) noexcept { return code < 0x20u || (code >= 0x7Fu && code <= 0x9Fu); }

}  // namespace

std::optional<UnsafeCharacter> find_unsafe_character(std::string_view text) noexcept {
  for (std::size_t i = 0; i < text.size();) {
    const Decoded d = decode_at(text, i);
    const auto first = static_cast<std::uint8_t>(text[i]);
    if (d.length == 0) return UnsafeCharacter{i, std::nullopt, first};
    if (is_control(d.code)) return UnsafeCharacter{i, d.code, first};
    i += d.length;
  }
  return std::nullopt;
}

std::string escape_text(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  char buf[8];
  for (std::size_t i = 0; i < text.size();) {
    const Decoded d = decode_at(text, i);
    if (d.length == 0) {
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(static_cast<unsigned char>(text[i])));
      out += buf;
      ++i;
      continue;
    }
    if (d.code == '\\') {
      out += "\\\\";
    } else if (d.code == '\n') {
      out += "\\n";
    } else if (d.code == '\r') {
      out += "\\r";
    } else if (d.code == '\t') {
      out += "\\t";
    } else if (d.code < 0x20u || d.code == 0x7Fu) {
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(d.code));
      out += buf;
    } else if (is_control(d.code)) {
      std::snprintf(buf, sizeof buf, "\\u%04x", static_cast<unsigned>(d.code));
      out += buf;
    } else {
      out.append(text.substr(i, d.length));
    }
    i += d.length;
  }
  return out;
}

}  // namespace common
