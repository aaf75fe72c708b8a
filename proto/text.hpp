#pragma once
// Text fields a person will read (a client's name in hello, a session's
// note) are refused when they hold control characters or invalid UTF-8
// (PROTOCOL.md section 1, "Text fields"): rcss prints names in its status
// and monitor views and obms writes them to its log, where an ESC sequence
// or a newline would act on the reader's terminal or forge a line. The
// definition of a control character is common/text.hpp's.

#include <cstddef>
#include <string>
#include <string_view>

#include "common/result.hpp"
#include "proto/codec.hpp"

namespace proto {

/// Ok when `value` is printable UTF-8 (no C0 control, DEL, C1 control, or
/// invalid byte). Otherwise bad_field naming `field` and the byte offset,
/// e.g. "hello.name: control character U+001B at byte 3 (text fields must be printable UTF-8)".
[[nodiscard]] common::Result<void> check_printable(std::string_view value, std::string_view field);

/// get_string (1..max_bytes bytes), then check_printable.
[[nodiscard]] common::Result<std::string> get_text(const Json& obj, std::string_view key, std::size_t max_bytes,
                                                   std::string_view where);

/// `j` as one line of JSON that is safe to print on a terminal: every
/// character outside printable ASCII is written as a \uXXXX escape (C1
/// controls survive plain dump() as raw UTF-8), invalid UTF-8 is replaced.
/// No trailing newline.
[[nodiscard]] std::string printable_json(const Json& j);

}  // namespace proto
