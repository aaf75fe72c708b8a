#include "hal/can/can_socket.hpp"

#include <fcntl.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace hal::can {

common::Result<CanSocket> CanSocket::open(const std::string& interface) {
  if (interface.empty() || interface.size() >= IFNAMSIZ) {
    return common::fail("bad_config", "CAN interface name '" + interface + "' is empty or longer than " +
                                          std::to_string(IFNAMSIZ - 1) + " characters");
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    const int e = errno;
    if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT || e == EINVAL) {
      return common::fail("no_can_support", "CAN interface " + interface +
                                                ": this kernel has no SocketCAN support (socket(PF_CAN, CAN_RAW): " +
                                                std::strerror(e) + "); modprobe can can-raw, or use a serial MCM");
    }
    return common::fail("io", "CAN interface " + interface + ": socket(PF_CAN) failed: " + std::strerror(e));
  }
  CanSocket s(fd, interface);
  ifreq ifr{};
  std::memcpy(ifr.ifr_name, interface.c_str(), interface.size() + 1);
  if (::ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
    return common::fail("no_device", "CAN interface " + interface + " does not exist (ip link show; ip link set " +
                                         interface + " up type can bitrate 500000)");
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = ifr.ifr_ifindex;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0) {
    return common::fail("io", "CAN interface " + interface + ": bind failed: " + std::strerror(errno));
  }
  return s;
}

CanSocket CanSocket::adopt(int fd, std::string name) {
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  return CanSocket(fd, std::move(name));
}

bool CanSocket::send(const can_frame& f) noexcept {
  if (!fd_.valid()) return false;
  // MSG_NOSIGNAL: a closed peer (socketpair) must not kill the process.
  return ::send(fd_.get(), &f, sizeof f, MSG_NOSIGNAL) == static_cast<ssize_t>(sizeof f);
}

std::optional<can_frame> CanSocket::receive(int timeout_ms, bool& failed) noexcept {
  failed = false;
  if (!fd_.valid()) {
    failed = true;
    return std::nullopt;
  }
  pollfd p{fd_.get(), POLLIN, 0};
  const int r = ::poll(&p, 1, timeout_ms);
  if (r < 0) {
    failed = errno != EINTR;
    return std::nullopt;
  }
  if (r == 0) return std::nullopt;
  if ((p.revents & POLLIN) == 0) {
    failed = (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
    return std::nullopt;
  }
  can_frame f{};
  const ssize_t n = ::read(fd_.get(), &f, sizeof f);
  if (n == static_cast<ssize_t>(sizeof f)) return f;
  if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) failed = true;
  return std::nullopt;  // a short record is no frame: dropped
}

}  // namespace hal::can
