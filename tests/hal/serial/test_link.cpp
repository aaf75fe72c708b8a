// BoardLink and the serial drivers over a socketpair, with the emulator's
// firmware logic on the other end, plus open_serial_port on a real pty.
// These use threads (the link's reader), so they wait with generous
// deadlines for conditions, never for exact times.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <thread>

#include "hal/serial/mcm.hpp"
#include "hal/serial/scm.hpp"
#include "hal/serial/serial_port.hpp"
#include "tests/support/eventually.hpp"
#include "tools/board_emu/firmware.hpp"

using namespace hal::serial;
using namespace std::chrono_literals;
using obms_test::eventually;

namespace {

/// The far end of a socketpair running McmFirmware and (optionally) a feed of
/// ENCODER_FEEDBACK every 20 ms. The test can cut the line (close the end)
/// and offer a new one to the next open.
class FakeMcmBoard {
 public:
  explicit FakeMcmBoard(std::uint8_t version = kProtocolVersion, bool feed = true) : fw_(version), feed_(feed) {
    thread_ = std::thread([this] { run(); });
  }
  ~FakeMcmBoard() {
    stop_ = true;
    thread_.join();
  }
  /// The opener the link uses: a fresh socketpair, board end kept here.
  common::Result<Fd> open() {
    if (!plugged_) return common::fail("no_device", "unplugged");
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) return common::fail("io", "socketpair");
    ::fcntl(sv[0], F_SETFL, O_NONBLOCK);
    ::fcntl(sv[1], F_SETFL, O_NONBLOCK);
    std::lock_guard lock(mutex_);
    board_end_ = Fd(sv[1]);
    decoder_.reset();
    return Fd(sv[0]);
  }
  void unplug() {
    plugged_ = false;
    std::lock_guard lock(mutex_);
    board_end_.reset();
  }
  void replug() { plugged_ = true; }
  void set_silent(bool s) { silent_ = s; }
  /// Writes raw bytes to the host (bit-error tests).
  void inject(const std::vector<std::uint8_t>& bytes) {
    std::lock_guard lock(mutex_);
    if (board_end_.valid()) (void)!hal::serial::write_no_sigpipe(board_end_.get(), bytes.data(), bytes.size());
  }
  board_emu::McmFirmware snapshot() {
    std::lock_guard lock(mutex_);
    return fw_;
  }

 private:
  void send(const Frame& f) {
    std::array<std::uint8_t, kMaxFrameSize> buf{};
    const std::size_t n = encode(f, buf);
    if (board_end_.valid()) (void)!hal::serial::write_no_sigpipe(board_end_.get(), buf.data(), n);
  }
  void run() {
    auto next_feed = std::chrono::steady_clock::now();
    while (!stop_) {
      {
        std::lock_guard lock(mutex_);
        const auto now = steady_now();
        if (board_end_.valid() && !silent_) {
          std::array<std::uint8_t, 256> buf{};
          const ssize_t n = ::read(board_end_.get(), buf.data(), buf.size());
          if (n > 0) {
            std::vector<Frame> out;
            decoder_.push(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)),
                          [&](const Frame& f) { fw_.on_frame(f, now, out); });
            for (const auto& f : out) send(f);
          }
          fw_.tick(now);
          if (feed_ && std::chrono::steady_clock::now() >= next_feed) {
            const auto sp = fw_.effective_setpoint_rad_s();
            send(fw_.feedback(now, {ticks_, ticks_}, sp));
            ticks_ += 10;
            next_feed += 20ms;
          }
        }
      }
      std::this_thread::sleep_for(2ms);
    }
  }

  std::mutex mutex_;
  board_emu::McmFirmware fw_;
  bool feed_;
  Decoder decoder_;
  Fd board_end_;
  std::atomic<bool> plugged_{true};
  std::atomic<bool> silent_{false};
  std::atomic<bool> stop_{false};
  std::int64_t ticks_ = 0;
  std::thread thread_;
};

McmConfig mcm_config() {
  McmConfig c;
  c.device = "socketpair";
  c.silence_timeout = 150ms;
  c.hello_timeout = 300ms;
  return c;
}

}  // namespace

TEST(SerialPort, MissingDeviceIsNamed) {
  auto r = open_serial_port("/dev/does-not-exist-obms", 115200);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_device");
  EXPECT_NE(r.error().message.find("/dev/does-not-exist-obms"), std::string::npos);
}

TEST(SerialPort, NonTtyIsRefused) {
  auto r = open_serial_port("/dev/null", 115200);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "not_serial");
}

TEST(SerialPort, UnsupportedBaudIsRefused) {
  auto r = open_serial_port("/dev/null", 12345);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_baud");
}

TEST(SerialPort, OpensAPtySlaveInRawModeAndPassesBinaryBytes) {
  const int master = ::posix_openpt(O_RDWR | O_NOCTTY);
  ASSERT_GE(master, 0);
  ASSERT_EQ(::grantpt(master), 0);
  ASSERT_EQ(::unlockpt(master), 0);
  auto port = open_serial_port(::ptsname(master), 115200);
  ASSERT_TRUE(port) << port.error().message;
  // 0x0D, 0x03 and 0x11 would be translated or eaten by a cooked tty.
  const std::array<std::uint8_t, 4> sent{0x0D, 0x03, 0x11, 0xA5};
  ASSERT_EQ(::write(master, sent.data(), sent.size()), 4);
  std::array<std::uint8_t, 4> got{};
  ASSERT_TRUE(eventually([&] {
    const ssize_t n = ::read(port->get(), got.data(), got.size());
    return n == 4;
  }));
  EXPECT_EQ(got, sent);
  ::close(master);
}

TEST(BoardLink, ConfiguresAgainstTheMcmFirmware) {
  FakeMcmBoard board;
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  auto r = mcm.configure();
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(mcm.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] {
    (void)mcm.write(hal::WheelCommand{1.0, -1.0});
    return mcm.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 0.9 &&
           frame.encoder_ticks[0] > 0;
  }));
  EXPECT_NEAR(frame.wheel_speed_rad_s[1], -1.0, 1e-9);
  EXPECT_GT(frame.encoder_ticks[0], 0);
}

TEST(BoardLink, WrongProtocolVersionIsAClearConfigureError) {
  FakeMcmBoard board(7);
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  auto r = mcm.configure();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "protocol_version");
  EXPECT_NE(r.error().message.find("version 7"), std::string::npos);
}

TEST(BoardLink, SensorBoardOnTheMotorPathIsAWrongBoardError) {
  // An SCM firmware answers where the MCM was expected (swapped cables).
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv), 0);
  Fd board_end(sv[1]);
  std::atomic<bool> stop{false};
  std::thread scm([&] {
    board_emu::ScmFirmware fw(nullptr);
    Decoder d;
    while (!stop) {
      std::array<std::uint8_t, 64> buf{};
      const ssize_t n = ::recv(board_end.get(), buf.data(), buf.size(), MSG_DONTWAIT);
      if (n > 0) {
        std::vector<Frame> out;
        d.push(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)),
               [&](const Frame& f) { fw.on_frame(f, common::Duration{0}, out); });
        for (const auto& f : out) {
          std::array<std::uint8_t, kMaxFrameSize> b{};
          (void)!hal::serial::write_no_sigpipe(board_end.get(), b.data(), encode(f, b));
        }
      }
      std::this_thread::sleep_for(2ms);
    }
  });
  bool opened = false;
  SerialMcm mcm(mcm_config(), [&]() -> common::Result<Fd> {
    if (opened) return common::fail("no_device", "gone");
    opened = true;
    return Fd(sv[0]);
  });
  auto r = mcm.configure();
  stop = true;
  scm.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "wrong_board");
}

TEST(BoardLink, NoReplyIsAClearConfigureError) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv), 0);
  Fd mute_board(sv[1]);
  SerialMcm mcm(mcm_config(), [&] { return common::Result<Fd>(Fd(::dup(sv[0]))); });
  auto r = mcm.configure();
  ::close(sv[0]);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_reply");
}

TEST(BoardLink, SilentBoardIsAFaultAndRecoversWhenItSpeaksAgain) {
  FakeMcmBoard board;
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  ASSERT_TRUE(mcm.configure());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
  board.set_silent(true);
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::error; }));
  EXPECT_FALSE(mcm.health().ok);
  EXPECT_EQ(mcm.health().timeouts, 1U);
  board.set_silent(false);
  EXPECT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
}

TEST(BoardLink, ReconnectsAfterTheLineDrops) {
  FakeMcmBoard board;
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  ASSERT_TRUE(mcm.configure());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
  board.unplug();
  // A line that hung up is a device gone, not a silent board: the part asks
  // to be deactivated (BoardRobot then deactivates the robot).
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::deactivate; }));
  std::this_thread::sleep_for(200ms);  // a few failed re-opens with backoff
  board.replug();
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
  EXPECT_GE(mcm.link_stats().drops, 1U);
  EXPECT_GE(mcm.link_stats().reconnects, 1U);
}

TEST(BoardLink, CorruptFramesAreCountedAndNeverApplied) {
  FakeMcmBoard board(kProtocolVersion, false);
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  ASSERT_TRUE(mcm.configure());
  EncoderFeedback fb;
  fb.speed_rad_s = {9.0, 9.0};
  std::array<std::uint8_t, kMaxFrameSize> buf{};
  const std::size_t n = encode(pack(fb), buf);
  ASSERT_EQ(n, 23U);
  buf[10] ^= 0x01;
  const std::vector<std::uint8_t> bad(buf.begin(), buf.begin() + 23);
  for (int i = 0; i < 5; ++i) board.inject(bad);
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] { return mcm.link_stats().bad_frames >= 5; }));
  (void)mcm.read(common::Duration{0}, frame);
  EXPECT_EQ(frame.wheel_speed_rad_s[0], 0.0);
  EXPECT_GE(mcm.health().bad_frames, 5U);
}

TEST(BoardLink, OvercurrentReportedByTheMcmIsAFault) {
  FakeMcmBoard board;
  SerialMcm mcm(mcm_config(), [&] { return board.open(); });
  ASSERT_TRUE(mcm.configure());
  hal::SensorFrame frame;
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
  auto status_bytes = [](std::uint16_t bits) {
    std::array<std::uint8_t, kMaxFrameSize> buf{};
    const std::size_t n = encode(pack(StatusMsg{bits, 0}), buf);
    return std::vector<std::uint8_t>(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  };
  board.inject(status_bytes(kMcmOvercurrent));
  ASSERT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::error; }));
  EXPECT_FALSE(mcm.health().ok);
  board.inject(status_bytes(0));
  EXPECT_TRUE(eventually([&] { return mcm.read(common::Duration{0}, frame) == hal::Status::ok; }));
}
