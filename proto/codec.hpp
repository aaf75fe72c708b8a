#pragma once
// NDJSON framing and message decoding (PROTOCOL.md sections 1-2). Pure
// functions and one small buffer class: shared by the daemon, the client
// library and the fuzzer.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "proto/protocol.hpp"

namespace proto {

using Json = nlohmann::json;

/// Accumulates received bytes and cuts them into lines with a checked length.
class LineBuffer {
 public:
  /// A buffer refusing lines longer than max_line_bytes (newline not counted).
  explicit LineBuffer(std::size_t max_line_bytes = kDefaultMaxLineBytes);

  /// Appends received bytes.
  void feed(std::string_view bytes);
  /// Next complete line without its "\n" (and "\r"), or nullopt when none is
  /// complete yet. Empty lines and lines of only spaces, tabs and CRs are skipped. Once overflowed() is true, no
  /// more lines come out: framing is lost.
  std::optional<std::string> next_line();
  /// True when a line longer than the limit arrived (complete or not).
  [[nodiscard]] bool overflowed() const noexcept { return overflowed_; }
  /// Bytes held but not yet returned.
  [[nodiscard]] std::size_t buffered() const noexcept { return buffer_.size() - start_; }

 private:
  std::size_t max_line_bytes_;
  std::string buffer_;
  std::size_t start_ = 0;     // first unconsumed byte
  std::size_t scanned_ = 0;   // bytes after start_ already known to hold no '\n'
  bool overflowed_ = false;
};

/// A decoded message: its type, its optional request id and the whole object.
struct Message {
  std::string type;              ///< the "type" field
  std::optional<std::uint64_t> id;  ///< the "id" field, when present and valid
  Json body;                     ///< the complete object (fields read with the helpers below)
};

/// Parses one line. Errors (codes in PROTOCOL.md): bad_json, bad_message,
/// bad_field (an "id" that is not a whole number in 0..2^53-1). Never throws.
[[nodiscard]] common::Result<Message> decode(std::string_view line) noexcept;

/// Serialises one message as a line (with the trailing "\n"). Never throws:
/// invalid UTF-8 in strings is replaced.
[[nodiscard]] std::string encode(const Json& message);

/// Field readers: `where` prefixes the message ("drive.left: ...").
/// Missing -> missing_field; wrong type, not finite, out of [lo, hi] -> bad_field.
[[nodiscard]] common::Result<double> get_number(const Json& obj, std::string_view key, double lo, double hi,
                                                std::string_view where);
/// A whole number in [0, hi] (hi at most 2^53-1).
[[nodiscard]] common::Result<std::uint64_t> get_uint(const Json& obj, std::string_view key, std::uint64_t hi,
                                                     std::string_view where);
[[nodiscard]] common::Result<bool> get_bool(const Json& obj, std::string_view key, std::string_view where);
/// A string of 1..max_bytes bytes.
[[nodiscard]] common::Result<std::string> get_string(const Json& obj, std::string_view key, std::size_t max_bytes,
                                                     std::string_view where);
/// True when obj has key (any value but null).
[[nodiscard]] bool has(const Json& obj, std::string_view key);

/// {"type":"reply","id":id,"result":result}
[[nodiscard]] Json make_reply(std::uint64_t id, Json result);
/// {"type":"error","id":id-or-null,"error":{"code":..,"message":..}}
[[nodiscard]] Json make_error(std::optional<std::uint64_t> id, std::string_view code, std::string_view message);
/// The same with a typed code (the wire string of `code`).
[[nodiscard]] Json make_error(std::optional<std::uint64_t> id, ErrorCode code, std::string_view message);
/// {"type":"event","event":name, ...fields}
[[nodiscard]] Json make_event(std::string_view name, Json fields = Json::object());
/// "where.key": the path of a field that error messages name.
[[nodiscard]] std::string field_path(std::string_view where, std::string_view key);

}  // namespace proto
