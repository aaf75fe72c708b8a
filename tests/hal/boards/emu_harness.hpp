#pragma once
// The board emulator core (the same firmware code board-emu runs) on the far
// end of socketpairs, with a kinematic plant, pumped by a thread on the
// steady clock. The serial opener attaches a fresh socketpair per open, so
// reconnects work as with a real device.
#include <fcntl.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <functional>
#include <mutex>
#include <thread>

#include "tools/board_emu/emulator.hpp"

namespace test_boards {

class EmuHarness {
 public:
  explicit EmuHarness(board_emu::FaultOptions faults = {}, std::uint8_t mcm_version = hal::serial::kProtocolVersion)
      : emu_(plant_, faults, mcm_version) {
    thread_ = std::thread([this] { run(); });
  }
  ~EmuHarness() {
    stop_ = true;
    thread_.join();
  }
  /// Opener for devices named "emu:mcm" / "emu:scm".
  common::Result<hal::serial::Fd> open(const std::string& device) {
    const auto kind = device == "emu:mcm" ? hal::serial::BoardKind::mcm : hal::serial::BoardKind::scm;
    if (device != "emu:mcm" && device != "emu:scm") return common::fail("no_device", device + " does not exist");
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) return common::fail("io", "socketpair");
    ::fcntl(sv[0], F_SETFL, O_NONBLOCK);
    ::fcntl(sv[1], F_SETFL, O_NONBLOCK);
    std::lock_guard lock(mutex_);
    emu_.attach(kind, hal::serial::Fd(sv[1]));
    return hal::serial::Fd(sv[0]);
  }
  /// Runs fn under the emulator's lock.
  void with(const std::function<void(board_emu::BoardEmulator&, board_emu::KinematicPlant&)>& fn) {
    std::lock_guard lock(mutex_);
    fn(emu_, plant_);
  }

 private:
  void run() {
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop_) {
      {
        std::lock_guard lock(mutex_);
        emu_.pump(std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now() - t0));
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }

  board_emu::KinematicPlant plant_;
  board_emu::BoardEmulator emu_;
  std::mutex mutex_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace test_boards
