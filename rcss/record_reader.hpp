#pragma once
// Reading fixed-size records (struct js_event, struct input_event) from a
// non-blocking input device, shared by the js and evdev readers: drain
// everything that is there in whole records, keep the bytes of a record a
// pipe split across two reads, and say why reading stopped. A stack buffer
// of whole records: no allocation in the drive loop.

#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstddef>
#include <cstring>

namespace rcss {

/// Why read_records() returned.
struct RecordReadEnd {
  enum class Kind { drained, end_of_file, error, refused } kind;
  int error_number = 0;  ///< errno for `error` (ENODEV when unplugged)
};

/// Reads `fd` until it would block, calling `on_record(const Record&)` for
/// each whole record; `on_record` returns false to stop at a record it
/// refuses. `partial`/`partial_len` carry a split record between calls; at
/// end of file `partial_len` says how many bytes of one were left.
template <class Record, class OnRecord>
RecordReadEnd read_records(int fd, std::array<unsigned char, sizeof(Record)>& partial, std::size_t& partial_len,
                           OnRecord&& on_record) noexcept {
  std::array<unsigned char, 64 * sizeof(Record)> buffer{};
  for (;;) {
    std::memcpy(buffer.data(), partial.data(), partial_len);
    const ssize_t n = ::read(fd, buffer.data() + partial_len, buffer.size() - partial_len);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN || errno == EWOULDBLOCK) return {RecordReadEnd::Kind::drained};
      return {RecordReadEnd::Kind::error, errno};
    }
    if (n == 0) return {RecordReadEnd::Kind::end_of_file};
    const std::size_t total = partial_len + static_cast<std::size_t>(n);
    std::size_t offset = 0;
    for (; offset + sizeof(Record) <= total; offset += sizeof(Record)) {
      Record record{};
      std::memcpy(&record, buffer.data() + offset, sizeof(record));
      if (!on_record(record)) return {RecordReadEnd::Kind::refused};
    }
    // A pipe may split a record across reads (a device never does).
    partial_len = total - offset;
    std::memcpy(partial.data(), buffer.data() + offset, partial_len);
  }
}

}  // namespace rcss
