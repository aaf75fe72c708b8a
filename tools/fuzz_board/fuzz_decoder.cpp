// libFuzzer target for the board frame decoder and message parsers.
// Oracles (abort on violation, so the fuzzer reports them):
//  - the frames delivered do not depend on how the stream is split;
//  - every delivered frame has a legal length and re-encodes with a valid CRC;
//  - every message that parses packs back to exactly the same payload.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "hal/serial/frame.hpp"
#include "hal/serial/messages.hpp"

using namespace hal::serial;

namespace {

void require(bool ok) {
  if (!ok) std::abort();
}

bool same_payload(const Frame& a, const Frame& b) {
  return a.type == b.type && a.length == b.length && std::memcmp(a.payload.data(), b.payload.data(), a.length) == 0;
}

template <class Parsed>
void round_trip(const Frame& f, const Parsed& parsed) {
  if (!parsed) return;
  require(same_payload(pack(*parsed), f));
}

void check_messages(const Frame& f) {
  round_trip(f, parse_hello(f));
  round_trip(f, parse_hello_reply(f));
  round_trip(f, parse_status(f));
  round_trip(f, parse_wheel_velocity(f));
  round_trip(f, parse_encoder_feedback(f));
  round_trip(f, parse_motor_enable(f));
  round_trip(f, parse_sonar_ranges(f));
  round_trip(f, parse_attitude(f));
  round_trip(f, parse_safety(f));
  round_trip(f, parse_i2c_transfer(f));
  round_trip(f, parse_i2c_result(f));
  if (auto g = parse_pid_gains(f)) require(same_payload(pack(*g, static_cast<MsgType>(f.type)), f));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::size_t chunk = 1 + data[0] % 17;  // the first byte chooses a split
  const std::span<const std::uint8_t> stream(data + 1, size - 1);

  std::vector<Frame> whole;
  Decoder a;
  a.push(stream, [&](const Frame& f) { whole.push_back(f); });

  std::vector<Frame> split;
  Decoder b;
  for (std::size_t i = 0; i < stream.size(); i += chunk) {
    b.push(stream.subspan(i, std::min(chunk, stream.size() - i)), [&](const Frame& f) { split.push_back(f); });
  }
  require(whole.size() == split.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    require(same_payload(whole[i], split[i]) && whole[i].seq == split[i].seq);
  }
  require(a.stats().frames == whole.size());

  std::size_t delivered_bytes = 0;
  for (const auto& f : whole) {
    require(f.length <= kMaxPayload);
    std::array<std::uint8_t, kMaxFrameSize> buf{};
    const std::size_t n = encode(f, buf);
    require(n == kHeaderSize + f.length + kCrcSize);
    delivered_bytes += n;
    Decoder c;
    std::size_t again = 0;
    c.push(std::span<const std::uint8_t>(buf.data(), n), [&](const Frame& g) {
      require(same_payload(g, f));
      ++again;
    });
    require(again == 1);
    check_messages(f);
  }
  require(delivered_bytes <= stream.size());
  return 0;
}
