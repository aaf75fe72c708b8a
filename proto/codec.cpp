#include "proto/codec.hpp"

#include <cmath>
#include <string>

namespace proto {

std::string field_path(std::string_view where, std::string_view key) {
  std::string s(where);
  s += '.';
  s += key;
  return s;
}

std::string_view to_string(Role role) noexcept { return role == Role::control ? "control" : "monitor"; }

std::optional<Role> parse_role(std::string_view name) noexcept {
  if (name == "control") return Role::control;
  if (name == "monitor") return Role::monitor;
  return std::nullopt;
}

LineBuffer::LineBuffer(std::size_t max_line_bytes) : max_line_bytes_(max_line_bytes) {}

void LineBuffer::feed(std::string_view bytes) {
  if (overflowed_) return;
  // Compact once the consumed prefix dominates, so the buffer stays bounded.
  if (start_ > 0 && start_ >= buffer_.size() / 2) {
    buffer_.erase(0, start_);
    start_ = 0;
  }
  buffer_.append(bytes);
}

std::optional<std::string> LineBuffer::next_line() {
  while (!overflowed_) {
    const std::size_t from = start_ + scanned_;
    const std::size_t nl = buffer_.find('\n', from);
    if (nl == std::string::npos) {
      scanned_ = buffer_.size() - start_;
      // An unfinished line already longer than the limit (+1 for a '\r').
      if (scanned_ > max_line_bytes_ + 1) overflowed_ = true;
      return std::nullopt;
    }
    std::size_t end = nl;
    if (end > start_ && buffer_[end - 1] == '\r') --end;
    const std::size_t len = end - start_;
    if (len > max_line_bytes_) {
      overflowed_ = true;
      return std::nullopt;
    }
    std::string line = buffer_.substr(start_, len);
    start_ = nl + 1;
    scanned_ = 0;
    if (start_ == buffer_.size()) {
      buffer_.clear();
      start_ = 0;
    }
    // Blank lines are skipped, whitespace-only ones too (PROTOCOL.md section
    // 1): JSON's own whitespace between messages is not an error.
    if (line.find_first_not_of(" \t\r") != std::string::npos) return line;
  }
  return std::nullopt;
}

namespace {

// Short rendering of an offending value for error messages.
std::string show(const Json& v) {
  std::string s = v.dump(-1, ' ', false, Json::error_handler_t::replace);
  if (s.size() > 40) s = s.substr(0, 37) + "...";
  return s;
}

}  // namespace

common::Result<Message> decode(std::string_view line) noexcept {
  try {
    Json j = Json::parse(line.begin(), line.end(), nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return common::fail(std::string(code::bad_json), "the line is not valid JSON");
    if (!j.is_object()) return common::fail(std::string(code::bad_message), "a message must be a JSON object");
    const auto t = j.find("type");
    if (t == j.end()) return common::fail(std::string(code::bad_message), "the message has no \"type\" field");
    if (!t->is_string()) return common::fail(std::string(code::bad_message), "\"type\" must be a string, got " + show(*t));
    Message m;
    m.type = t->get<std::string>();
    const auto id = j.find("id");
    if (id != j.end() && !id->is_null()) {
      bool ok = false;
      if (id->is_number_unsigned()) {
        ok = id->get<std::uint64_t>() <= kMaxJsonInteger;
      } else if (id->is_number_integer()) {
        ok = id->get<std::int64_t>() >= 0;
      } else if (id->is_number_float()) {
        const double d = id->get<double>();
        ok = std::isfinite(d) && d >= 0 && d <= static_cast<double>(kMaxJsonInteger) && std::floor(d) == d;
      }
      if (!ok) {
        return common::fail(std::string(code::bad_field),
                            m.type + ".id: must be a whole number in 0..2^53-1, got " + show(*id));
      }
      m.id = id->is_number_float() ? static_cast<std::uint64_t>(id->get<double>()) : id->get<std::uint64_t>();
    }
    m.body = std::move(j);
    return m;
  } catch (const std::exception& e) {
    return common::fail(std::string(code::bad_json), std::string("cannot decode the line: ") + e.what());
  }
}

std::string encode(const Json& message) {
  std::string s = message.dump(-1, ' ', false, Json::error_handler_t::replace);
  s += '\n';
  return s;
}

bool has(const Json& obj, std::string_view key) {
  if (!obj.is_object()) return false;
  const auto it = obj.find(key);
  return it != obj.end() && !it->is_null();
}

common::Result<double> get_number(const Json& obj, std::string_view key, double lo, double hi,
                                  std::string_view where) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    return common::fail(std::string(code::missing_field), field_path(where, key) + " is required (a number)");
  }
  if (!it->is_number()) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": must be a number, got " + show(*it));
  }
  const double v = it->get<double>();
  if (!std::isfinite(v)) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": must be finite, got " + show(*it));
  }
  if (v < lo || v > hi) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": " + show(*it) + " is outside [" +
                                                          Json(lo).dump() + ", " + Json(hi).dump() + "]");
  }
  return v;
}

common::Result<std::uint64_t> get_uint(const Json& obj, std::string_view key, std::uint64_t hi,
                                       std::string_view where) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    return common::fail(std::string(code::missing_field), field_path(where, key) + " is required (a whole number)");
  }
  std::uint64_t v = 0;
  bool ok = false;
  if (it->is_number_unsigned()) {
    v = it->get<std::uint64_t>();
    ok = true;
  } else if (it->is_number_integer()) {
    ok = it->get<std::int64_t>() >= 0;
    if (ok) v = static_cast<std::uint64_t>(it->get<std::int64_t>());
  } else if (it->is_number_float()) {
    const double d = it->get<double>();
    ok = std::isfinite(d) && d >= 0 && d <= static_cast<double>(kMaxJsonInteger) && std::floor(d) == d;
    if (ok) v = static_cast<std::uint64_t>(d);
  }
  const std::uint64_t limit = hi < kMaxJsonInteger ? hi : kMaxJsonInteger;
  if (!ok || v > limit) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": must be a whole number in 0.." +
                                                          std::to_string(limit) + ", got " + show(*it));
  }
  return v;
}

common::Result<bool> get_bool(const Json& obj, std::string_view key, std::string_view where) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    return common::fail(std::string(code::missing_field), field_path(where, key) + " is required (true or false)");
  }
  if (!it->is_boolean()) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": must be true or false, got " + show(*it));
  }
  return it->get<bool>();
}

common::Result<std::string> get_string(const Json& obj, std::string_view key, std::size_t max_bytes,
                                       std::string_view where) {
  const auto it = obj.find(key);
  if (it == obj.end() || it->is_null()) {
    return common::fail(std::string(code::missing_field), field_path(where, key) + " is required (a string)");
  }
  if (!it->is_string()) {
    return common::fail(std::string(code::bad_field), field_path(where, key) + ": must be a string, got " + show(*it));
  }
  std::string s = it->get<std::string>();
  if (s.empty() || s.size() > max_bytes) {
    return common::fail(std::string(code::bad_field),
                        field_path(where, key) + ": must be 1.." + std::to_string(max_bytes) + " bytes long, got " +
                            std::to_string(s.size()));
  }
  return s;
}

Json make_reply(std::uint64_t id, Json result) {
  return Json{{"type", "reply"}, {"id", id}, {"result", std::move(result)}};
}

Json make_error(std::optional<std::uint64_t> id, std::string_view code_name, std::string_view message) {
  Json j{{"type", "error"}};
  j["id"] = id ? Json(*id) : Json(nullptr);
  j["error"] = Json{{"code", code_name}, {"message", message}};
  return j;
}

Json make_error(std::optional<std::uint64_t> id, ErrorCode code_value, std::string_view message) {
  return make_error(id, to_string(code_value), message);
}

Json make_event(std::string_view name, Json fields) {
  Json j{{"type", "event"}, {"event", name}};
  if (fields.is_object()) {
    for (auto& [k, v] : fields.items()) j[k] = v;
  }
  return j;
}

}  // namespace proto
