#pragma once
// Two DriveEmulators on the far end of a SOCK_SEQPACKET socketpair that
// carries struct can_frame records, the way a CAN bus would, pumped by a
// thread on the steady clock. Test double at the bus, not the driver.
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "hal/can/can_socket.hpp"
#include "hal/can/drive_emulator.hpp"

namespace test_can {

class DriveBus {
 public:
  explicit DriveBus(std::uint8_t version = hal::can::kCanProtocolVersion) : version_(version) {}
  ~DriveBus() { stop(); }

  /// The host's opener: a new socketpair; the drives sit on the other end.
  common::Result<hal::can::CanSocket> open() {
    stop();
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_CLOEXEC, 0, sv) != 0) return common::fail("io", "socketpair");
    far_ = hal::can::CanSocket::adopt(sv[1], "drives");
    auto sink = [this](const can_frame& f) { far_.send(f); };
    left_ = std::make_unique<hal::can::DriveEmulator>(1, 2048 / 6.283185307179586, sink, version_);
    right_ = std::make_unique<hal::can::DriveEmulator>(2, 2048 / 6.283185307179586, sink, version_);
    stop_ = false;
    thread_ = std::thread([this] { run(); });
    return hal::can::CanSocket::adopt(sv[0], "socketpair");
  }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  /// Runs fn(left, right) under the lock.
  void with(const std::function<void(hal::can::DriveEmulator&, hal::can::DriveEmulator&)>& fn) {
    std::lock_guard lock(mutex_);
    fn(*left_, *right_);
  }

 private:
  void run() {
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop_) {
      bool failed = false;
      auto f = far_.receive(1, failed);
      const auto now = std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now() - t0);
      std::lock_guard lock(mutex_);
      if (f) {
        left_->on_frame(*f, now);
        right_->on_frame(*f, now);
      }
      left_->step(now);
      right_->step(now);
    }
  }

  std::uint8_t version_;
  hal::can::CanSocket far_;
  std::unique_ptr<hal::can::DriveEmulator> left_, right_;
  std::mutex mutex_;
  std::atomic<bool> stop_{true};
  std::thread thread_;
};

}  // namespace test_can
