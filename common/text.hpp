#pragma once
// Text that came from outside (a client's name, a session note, a peer's
// error message, a broker's payload) must never reach a terminal or a log
// line raw: an ESC sequence could clear the operator's screen or recolour
// it, a newline could forge a log line. These two functions are the one
// definition of "unsafe" (C0 controls, DEL, C1 controls and bytes that are
// not valid UTF-8) for the whole project: proto/text.hpp refuses such text
// where it is received, and everything that prints peer text escapes it.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace common {

/// The first character of `text` that must not be printed raw.
struct UnsafeCharacter {
  std::size_t byte = 0;                ///< its offset in `text` (bytes, from 0)
  std::optional<std::uint32_t> code;   ///< its code point (a control); nullopt for a byte that is not valid UTF-8
  std::uint8_t first_byte = 0;         ///< the byte at `byte`
};

/// The first C0 control (U+0000..U+001F), DEL (U+007F), C1 control
/// (U+0080..U+009F) or invalid UTF-8 sequence (overlong, surrogate, beyond
/// U+10FFFF, truncated, stray continuation byte) in `text`; nullopt when
/// there is none.
[[nodiscard]] std::optional<UnsafeCharacter> find_unsafe_character(std::string_view text) noexcept;

/// `text` made safe to print: each unsafe character becomes a visible
/// escape (`\n`, `\r`, `\t`, `\x1b` for other C0 controls and DEL, `\u0085`
/// for C1 controls, `\xff` for each byte of invalid UTF-8), and a backslash
/// becomes `\\`, so an escape in the output always stands for one in the
/// input. Everything else (printable ASCII, valid UTF-8) is unchanged.
[[nodiscard]] std::string escape_text(std::string_view text);

}  // namespace common
