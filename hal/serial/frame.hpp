#pragma once
// Board protocol framing (hal/serial/PROTOCOL.md): sync bytes, length, type,
// sequence number, payload, CRC-16/CCITT-FALSE. Pure code over bytes: no I/O,
// no allocation, so the decoder runs in the reader thread and in the fuzzer.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace hal::serial {

inline constexpr std::uint8_t kSync0 = 0xA5;
inline constexpr std::uint8_t kSync1 = 0x5A;
/// Largest payload a frame may carry [bytes].
inline constexpr std::size_t kMaxPayload = 64;
/// sync0 sync1 len type seq.
inline constexpr std::size_t kHeaderSize = 5;
inline constexpr std::size_t kCrcSize = 2;
/// Largest whole frame on the wire [bytes].
inline constexpr std::size_t kMaxFrameSize = kHeaderSize + kMaxPayload + kCrcSize;

/// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
[[nodiscard]] std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept;

/// One decoded frame: a value type with a checked length.
struct Frame {
  std::uint8_t type = 0;
  std::uint8_t seq = 0;
  std::uint8_t length = 0;  ///< payload bytes used, <= kMaxPayload
  std::array<std::uint8_t, kMaxPayload> payload{};

  /// The used part of the payload.
  [[nodiscard]] std::span<const std::uint8_t> bytes() const noexcept { return {payload.data(), length}; }
};

/// Writes `frame` to `out` (at least kMaxFrameSize bytes). Returns the bytes
/// written, or 0 when the frame's length exceeds kMaxPayload or out is short.
[[nodiscard]] std::size_t encode(const Frame& frame, std::span<std::uint8_t> out) noexcept;

/// Decoder statistics since construction.
struct DecoderStats {
  std::uint32_t frames = 0;       ///< good frames delivered
  std::uint32_t bad_crc = 0;      ///< complete frames whose CRC did not match
  std::uint32_t bad_length = 0;   ///< headers with a length above kMaxPayload
  std::uint32_t skipped_bytes = 0;  ///< bytes discarded while hunting for sync
};

/// Byte-stream decoder. After any bad frame it re-scans from the byte after
/// the false sync, so a corrupted length never swallows the good frame that
/// follows. Never allocates.
class Decoder {
 public:
  /// Feeds bytes; calls on_frame(const Frame&) for each good frame, in order.
  template <class OnFrame>
  void push(std::span<const std::uint8_t> bytes, OnFrame&& on_frame) {
    for (std::uint8_t b : bytes) {
      buf_[size_++] = b;
      Frame f;
      while (parse_one(f)) on_frame(f);
    }
  }

  /// Drops a partial frame (after a reconnect, say).
  void reset() noexcept { size_ = 0; }
  [[nodiscard]] const DecoderStats& stats() const noexcept { return stats_; }

 private:
  /// Consumes buffered bytes; true when `out` holds a good frame.
  bool parse_one(Frame& out) noexcept;
  void drop_front(std::size_t n) noexcept;

  std::array<std::uint8_t, kMaxFrameSize> buf_{};
  std::size_t size_ = 0;
  DecoderStats stats_;
};

/// Little-endian field helpers for payload building and parsing.
namespace le {
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v & 0xFFU);
  p[1] = static_cast<std::uint8_t>(v >> 8U);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>((v >> (8U * static_cast<unsigned>(i))) & 0xFFU);
}
inline void put_i16(std::uint8_t* p, std::int16_t v) noexcept { put_u16(p, static_cast<std::uint16_t>(v)); }
inline void put_i32(std::uint8_t* p, std::int32_t v) noexcept { put_u32(p, static_cast<std::uint32_t>(v)); }
inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8U));
}
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8U) |
         (static_cast<std::uint32_t>(p[2]) << 16U) | (static_cast<std::uint32_t>(p[3]) << 24U);
}
inline std::int16_t get_i16(const std::uint8_t* p) noexcept { return static_cast<std::int16_t>(get_u16(p)); }
inline std::int32_t get_i32(const std::uint8_t* p) noexcept { return static_cast<std::int32_t>(get_u32(p)); }
}  // namespace le

}  // namespace hal::serial
