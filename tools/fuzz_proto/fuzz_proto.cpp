// libFuzzer target for the protocol decoder: framing (LineBuffer), message
// decoding, every field reader and the typed decoders must never crash, hang
// or throw on any input. Built with -DOBMS_FUZZ=ON (clang, -fsanitize=fuzzer);
// without it the same entry point is linked to a small main() that replays
// files given on the command line (the seed corpus test).

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "proto/codec.hpp"
#include "proto/messages.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  proto::LineBuffer buffer(proto::kDefaultMaxLineBytes);
  // Feed in two pieces so partial-line handling is exercised too.
  buffer.feed(bytes.substr(0, size / 2));
  buffer.feed(bytes.substr(size / 2));
  while (auto line = buffer.next_line()) {
    auto m = proto::decode(*line);
    if (!m) continue;
    const auto& body = m->body;
    (void)proto::get_number(body, "left", -1000.0, 1000.0, "fuzz");
    (void)proto::get_uint(body, "seq", proto::kMaxJsonInteger, "fuzz");
    (void)proto::get_bool(body, "on", "fuzz");
    (void)proto::get_string(body, "name", 64, "fuzz");
    (void)proto::telemetry_from_json(body);
    (void)proto::welcome_from_json(body);
    (void)proto::encode(body);
  }
  return 0;
}
