#include "proto/text.hpp"

#include <cstdio>

#include "common/text.hpp"
#include "proto/protocol.hpp"

namespace proto {

common::Result<void> check_printable(std::string_view value, std::string_view field) {
  const auto bad = common::find_unsafe_character(value);
  if (!bad) return {};
  char what[64];
  if (bad->code) {
    std::snprintf(what, sizeof what, "control character U+%04X", static_cast<unsigned>(*bad->code));
  } else {
    std::snprintf(what, sizeof what, "invalid UTF-8 (byte 0x%02X)", static_cast<unsigned>(bad->first_byte));
  }
  return common::fail(std::string(code::bad_field), std::string(field) + ": " + what + " at byte " +
                                                        std::to_string(bad->byte) +
                                                        " (text fields must be printable UTF-8)");
}

common::Result<std::string> get_text(const Json& obj, std::string_view key, std::size_t max_bytes,
                                     std::string_view where) {
  COMMON_TRY_VAR(s, get_string(obj, key, max_bytes, where));
  COMMON_TRY(check_printable(*s, field_path(where, key)));
  return std::move(*s);
}

std::string printable_json(const Json& j) { return j.dump(-1, ' ', /*ensure_ascii=*/true, Json::error_handler_t::replace); }

}  // namespace proto
