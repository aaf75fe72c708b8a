#include "hal/serial/serial_port.hpp"

#include <fcntl.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hal::serial {

namespace {

speed_t speed_for(int baud) noexcept {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return B0;
  }
}

}  // namespace

long write_no_sigpipe(int fd, const void* data, std::size_t size) noexcept {
  const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
  if (n >= 0 || errno != ENOTSOCK) return n;
  return ::write(fd, data, size);
}

bool is_supported_baud(int baud) noexcept { return speed_for(baud) != B0; }

common::Result<void> make_raw(int fd, int baud, const std::string& what) {
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    return common::fail("not_serial", what + " is not a serial port (tcgetattr: " + std::strerror(errno) + ")");
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | CSTOPB | PARENB);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  const speed_t speed = speed_for(baud);
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    return common::fail("io", what + ": tcsetattr failed: " + std::strerror(errno));
  }
  return {};
}

common::Result<Fd> open_serial_port(const std::string& path, int baud) {
  if (!is_supported_baud(baud)) {
    return common::fail("bad_baud", "serial device " + path + ": unsupported baud " + std::to_string(baud) +
                                        " (use 9600, 19200, 38400, 57600, 115200, 230400, 460800 or 921600)");
  }
  Fd fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!fd.valid()) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) {
      return common::fail("no_device", "serial device " + path + " does not exist (is the board plugged in?)");
    }
    return common::fail("io", "cannot open serial device " + path + ": " + std::strerror(e));
  }
  if (auto r = make_raw(fd.get(), baud, "serial device " + path); !r) return std::move(r).error();
  // Bytes queued before we opened are stale (an emulator writing to nobody).
  ::tcflush(fd.get(), TCIOFLUSH);
  return fd;
}

}  // namespace hal::serial
