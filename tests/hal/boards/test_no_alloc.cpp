// The cyclic calls of the board robot never allocate: global operator new is
// replaced by the counting one of tests/support/alloc_counter, which counts
// only on the calling (control) thread,
// while read()/write() run against the emulator firmware over socketpairs.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include <toml++/toml.h>

#include "hal/boards/board_robot.hpp"
#include "tests/hal/boards/emu_harness.hpp"
#include "tests/support/alloc_counter.hpp"
#include "tests/support/eventually.hpp"

TEST(BoardRobotCyclic, ReadAndWriteDoNotAllocate) {
  test_boards::EmuHarness emu;
  hal::BoardOpeners o;
  o.serial = [&emu](const std::string&, const std::string& device, int) { return emu.open(device); };
  const char* config = R"(
[boards.mcm]
kind = "serial_mcm"
device = "emu:mcm"
[boards.scm]
kind = "serial_scm"
device = "emu:scm"
)";
  auto robot = hal::make_board_robot(toml::parse(config), hal::RobotDescription{}, o);
  ASSERT_TRUE(robot);
  auto& r = **robot;
  ASSERT_TRUE(r.configure());
  ASSERT_TRUE(r.activate());
  hal::SensorFrame frame;
  ASSERT_TRUE(obms_test::eventually([&] {
    (void)r.write(hal::WheelCommand{1.0, 1.0});
    return r.read(common::Duration{0}, frame) == hal::Status::ok && frame.wheel_speed_rad_s[0] > 0.9;
  }));
  // The counter sees allocations on this thread (the replacement is in effect).
  obms_test::AllocCounter counter;
  static int* volatile sink = nullptr;  // volatile: the pair cannot be elided
  sink = new int(1);
  delete sink;
  ASSERT_EQ(counter.allocations(), 1U);
  std::size_t ok = 0;
  counter.reset();
  for (int i = 0; i < 100; ++i) {
    ok += r.read(common::Duration{i}, frame) == hal::Status::ok ? 1 : 0;
    ok += r.write(hal::WheelCommand{1.0, 1.0}) == hal::Status::ok ? 1 : 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  (void)r.emergency_stop();
  (void)r.reset_emergency_stop();
  EXPECT_EQ(counter.allocations(), 0U);
  EXPECT_EQ(ok, 200U);
}
