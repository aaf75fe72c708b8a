#pragma once
// A raw CAN socket (PF_CAN, CAN_RAW) bound to a named interface, or any fd
// that carries whole struct can_frame records (a SOCK_SEQPACKET socketpair in
// tests). RAII; non-blocking; never allocates in send/receive.

#include <linux/can.h>

#include <optional>
#include <string>

#include "common/result.hpp"
#include "common/unique_fd.hpp"

namespace hal::can {

class CanSocket {
 public:
  /// Opens PF_CAN/CAN_RAW on `interface` (e.g. "can0"). Errors:
  /// "no_can_support" (kernel lacks CAN: socket() fails), "no_device"
  /// (no such interface, SIOCGIFINDEX), "io" (bind).
  static common::Result<CanSocket> open(const std::string& interface);
  /// Adopts an fd carrying struct can_frame records (tests, other transports).
  static CanSocket adopt(int fd, std::string name);

  CanSocket() = default;  // movable, not copyable: the fd has one owner

  /// Sends one frame; false when the queue is full or the socket failed.
  bool send(const can_frame& f) noexcept;
  /// Waits up to timeout_ms for one frame; nullopt on timeout. Sets `failed`
  /// when the other end is gone or the socket errored.
  std::optional<can_frame> receive(int timeout_ms, bool& failed) noexcept;
  [[nodiscard]] int fd() const noexcept { return fd_.get(); }
  [[nodiscard]] const std::string& name() const noexcept { return name_; }

 private:
  CanSocket(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  common::UniqueFd fd_;
  std::string name_;
};

}  // namespace hal::can
