#pragma once
// RAII for file descriptors and a serial port opened in termios raw mode.

#include <cstddef>
#include <string>

#include "common/result.hpp"
#include "common/unique_fd.hpp"

namespace hal::serial {

/// Owns one file descriptor (common/unique_fd.hpp).
using Fd = common::UniqueFd;

/// Opens `path` as a serial line: raw 8N1, no flow control, non-blocking,
/// input flushed. Errors name the device: "no_device" when the path does not
/// exist, "not_serial" when it is no tty, "bad_baud" for an unsupported rate.
common::Result<Fd> open_serial_port(const std::string& path, int baud);

/// True when `baud` is one of the rates open_serial_port() accepts.
[[nodiscard]] bool is_supported_baud(int baud) noexcept;

/// write(2) that never raises SIGPIPE: sockets (socketpairs in tests,
/// emulators) use send(MSG_NOSIGNAL), anything else plain write.
long write_no_sigpipe(int fd, const void* data, std::size_t size) noexcept;

/// Puts an open tty fd into raw mode at `baud` (used by the emulator on its pty).
common::Result<void> make_raw(int fd, int baud, const std::string& what);

}  // namespace hal::serial
