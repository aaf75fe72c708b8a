#include "hal/serial/frame.hpp"

#include <boost/crc.hpp>
#include <cstring>

namespace hal::serial {

std::uint16_t crc16(std::span<const std::uint8_t> bytes) noexcept {
  boost::crc_optimal<16, 0x1021, 0xFFFF, 0x0000, false, false> crc;
  crc.process_bytes(bytes.data(), bytes.size());
  return static_cast<std::uint16_t>(crc.checksum());
}

std::size_t encode(const Frame& frame, std::span<std::uint8_t> out) noexcept {
  const std::size_t total = kHeaderSize + frame.length + kCrcSize;
  if (frame.length > kMaxPayload || out.size() < total) return 0;
  out[0] = kSync0;
  out[1] = kSync1;
  out[2] = frame.length;
  out[3] = frame.type;
  out[4] = frame.seq;
  if (frame.length > 0) std::memcpy(out.data() + kHeaderSize, frame.payload.data(), frame.length);
  // The CRC covers length, type, seq and payload: everything after the sync.
  const std::uint16_t crc = crc16(out.subspan(2, 3 + frame.length));
  le::put_u16(out.data() + kHeaderSize + frame.length, crc);
  return total;
}

void Decoder::drop_front(std::size_t n) noexcept {
  if (n >= size_) {
    size_ = 0;
    return;
  }
  std::memmove(buf_.data(), buf_.data() + n, size_ - n);
  size_ -= n;
}

bool Decoder::parse_one(Frame& out) noexcept {
  for (;;) {
    if (size_ == 0) return false;
    if (buf_[0] != kSync0) {
      ++stats_.skipped_bytes;
      drop_front(1);
      continue;
    }
    if (size_ < 2) return false;
    if (buf_[1] != kSync1) {
      ++stats_.skipped_bytes;
      drop_front(1);
      continue;
    }
    if (size_ < 3) return false;
    const std::size_t length = buf_[2];
    if (length > kMaxPayload) {
      ++stats_.bad_length;
      drop_front(1);
      continue;
    }
    const std::size_t total = kHeaderSize + length + kCrcSize;
    if (size_ < total) return false;
    const std::uint16_t want = le::get_u16(buf_.data() + kHeaderSize + length);
    const std::uint16_t have = crc16(std::span<const std::uint8_t>(buf_.data() + 2, 3 + length));
    if (want != have) {
      ++stats_.bad_crc;
      drop_front(1);  // re-scan: a real frame may start inside this one
      continue;
    }
    out.length = static_cast<std::uint8_t>(length);
    out.type = buf_[3];
    out.seq = buf_[4];
    if (length > 0) std::memcpy(out.payload.data(), buf_.data() + kHeaderSize, length);
    ++stats_.frames;
    drop_front(total);
    return true;
  }
}

}  // namespace hal::serial
