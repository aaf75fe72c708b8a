// Frame codec and decoder state machine over in-memory bytes (no I/O).
#include <gtest/gtest.h>

#include <string_view>
#include <vector>

#include "hal/serial/frame.hpp"
#include "hal/serial/messages.hpp"

using namespace hal::serial;

namespace {

std::vector<std::uint8_t> bytes_of(const Frame& f) {
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const std::size_t n = encode(f, buf);
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)};
}

std::vector<Frame> decode_all(Decoder& d, const std::vector<std::uint8_t>& in) {
  std::vector<Frame> out;
  d.push(in, [&](const Frame& f) { out.push_back(f); });
  return out;
}

}  // namespace

TEST(Crc16, MatchesTheCcittFalseCheckValue) {
  // The catalogue check value of CRC-16/CCITT-FALSE over ASCII "123456789".
  constexpr std::string_view check = "123456789";
  const auto* p = reinterpret_cast<const std::uint8_t*>(check.data());
  EXPECT_EQ(crc16({p, check.size()}), 0x29B1);
}

TEST(Codec, WorkedExampleFromProtocolMd) {
  // PROTOCOL.md: SET_WHEEL_VELOCITY left 1.5 rad/s, right -0.25 rad/s, seq 7.
  Frame f = pack(WheelVelocity{1.5, -0.25});
  f.seq = 7;
  const std::vector<std::uint8_t> want{0xA5, 0x5A, 0x04, 0x10, 0x07, 0xDC, 0x05, 0x06, 0xFF, 0xCF, 0xF5};
  EXPECT_EQ(bytes_of(f), want);
}

TEST(Codec, RoundTripsEveryLength) {
  for (std::size_t len = 0; len <= kMaxPayload; ++len) {
    Frame f;
    f.type = 0x42;
    f.seq = static_cast<std::uint8_t>(len);
    f.length = static_cast<std::uint8_t>(len);
    for (std::size_t i = 0; i < len; ++i) f.payload[i] = static_cast<std::uint8_t>(i * 7 + 1);
    Decoder d;
    auto got = decode_all(d, bytes_of(f));
    ASSERT_EQ(got.size(), 1U) << "length " << len;
    EXPECT_EQ(got[0].type, 0x42);
    EXPECT_EQ(got[0].seq, len);
    EXPECT_TRUE(std::equal(got[0].bytes().begin(), got[0].bytes().end(), f.bytes().begin(), f.bytes().end()));
  }
}

TEST(Codec, EncodeRefusesOverlongPayloadAndShortBuffer) {
  Frame f;
  f.length = kMaxPayload + 1;
  std::array<std::uint8_t, kMaxFrameSize + 8> buf{};
  EXPECT_EQ(encode(f, buf), 0U);
  f.length = 10;
  std::array<std::uint8_t, 10> small{};
  EXPECT_EQ(encode(f, small), 0U);
}

TEST(Decoder, SkipsGarbageAndHandlesByteByByteInput) {
  auto frame = bytes_of(pack(WheelVelocity{0.5, 0.5}));
  std::vector<std::uint8_t> in{0x00, 0xA5, 0x13, 0xFF, 0x5A};
  in.insert(in.end(), frame.begin(), frame.end());
  Decoder d;
  std::vector<Frame> got;
  for (std::uint8_t b : in) d.push(std::span<const std::uint8_t>(&b, 1), [&](const Frame& f) { got.push_back(f); });
  ASSERT_EQ(got.size(), 1U);
  EXPECT_TRUE(parse_wheel_velocity(got[0]).has_value());
  EXPECT_EQ(d.stats().skipped_bytes, 5U);
}

TEST(Decoder, DropsAndCountsABadCrcAndKeepsTheNextFrame) {
  auto bad = bytes_of(pack(WheelVelocity{3.0, 3.0}));
  bad[6] ^= 0x10;  // one bit flipped in the payload
  auto good = bytes_of(pack(WheelVelocity{0.1, 0.2}));
  std::vector<std::uint8_t> in = bad;
  in.insert(in.end(), good.begin(), good.end());
  Decoder d;
  auto got = decode_all(d, in);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_NEAR(parse_wheel_velocity(got[0])->left_rad_s, 0.1, 1e-9);
  EXPECT_EQ(d.stats().bad_crc, 1U);
}

TEST(Decoder, CorruptLengthDoesNotSwallowTheFollowingFrame) {
  auto bad = bytes_of(pack(WheelVelocity{1.0, 1.0}));
  bad[2] = 40;  // claims 40 payload bytes: the next frame lies inside that span
  auto good = bytes_of(pack(WheelVelocity{0.3, 0.3}));
  std::vector<std::uint8_t> in = bad;
  in.insert(in.end(), good.begin(), good.end());
  in.resize(in.size() + 60, 0x00);  // enough bytes for the false frame to complete
  Decoder d;
  auto got = decode_all(d, in);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_NEAR(parse_wheel_velocity(got[0])->left_rad_s, 0.3, 1e-9);
  EXPECT_EQ(d.stats().bad_crc, 1U);
}

TEST(Decoder, CountsLengthAboveTheMaximum) {
  std::vector<std::uint8_t> in{kSync0, kSync1, static_cast<std::uint8_t>(kMaxPayload + 1), 0x10, 0x00};
  auto good = bytes_of(pack(MotorEnable{true}));
  in.insert(in.end(), good.begin(), good.end());
  Decoder d;
  auto got = decode_all(d, in);
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(d.stats().bad_length, 1U);
}

TEST(Decoder, EveryFlippedBitOfAFrameIsDroppedNeverDeliveredAltered) {
  const auto frame = bytes_of(pack(WheelVelocity{2.0, -2.0}));
  for (std::size_t bit = 0; bit < frame.size() * 8; ++bit) {
    auto in = frame;
    in[bit / 8] ^= static_cast<std::uint8_t>(1U << (bit % 8));
    in.resize(in.size() + kMaxFrameSize, 0x00);  // flush a grown length
    Decoder d;
    auto got = decode_all(d, in);
    for (const auto& f : got) {
      // CRC-16 detects every single-bit error, so nothing altered gets through.
      auto v = parse_wheel_velocity(f);
      ASSERT_TRUE(v.has_value()) << "bit " << bit;
      EXPECT_NEAR(v->left_rad_s, 2.0, 1e-9) << "bit " << bit;
    }
    if (bit >= 16) {  // flips after the sync
      EXPECT_TRUE(got.empty()) << "bit " << bit;
    }
  }
}
