// The js_event reader fed through a real pipe(2): what the Linux joystick
// driver would deliver, record by record.
#include <fcntl.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>

#include "rcss/joystick.hpp"

namespace {

using rcss::JoystickReader;
using rcss::JoystickStatus;
using common::UniqueFd;

js_event record(std::uint8_t type, std::uint8_t number, std::int16_t value, std::uint32_t time_ms = 0) {
  js_event e{};
  e.time = time_ms;
  e.type = type;
  e.number = number;
  e.value = value;
  return e;
}

struct PipeFixture : ::testing::Test {
  void SetUp() override {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    write_end.reset(fds[1]);
    reader.emplace(UniqueFd(fds[0]), "test-pipe");
  }
  void put(const js_event& e) {
    ASSERT_EQ(::write(write_end.get(), &e, sizeof e), static_cast<ssize_t>(sizeof e));
  }
  UniqueFd write_end;
  std::optional<JoystickReader> reader;
};

TEST_F(PipeFixture, EmptyPipeIsNotAnErrorAndDoesNotBlock) {
  EXPECT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().live_events, 0u);
}

TEST_F(PipeFixture, AxisEventsUpdateAxisState) {
  put(record(JS_EVENT_AXIS, 1, -16384, 10));
  put(record(JS_EVENT_AXIS, 0, 32767, 12));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().axis[1], -16384);
  EXPECT_EQ(reader->state().axis[0], 32767);
  EXPECT_NEAR(reader->state().axis_normalised(1), -16384.0 / 32767.0, 1e-12);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(0), 1.0);
  EXPECT_EQ(reader->state().last_event_time_ms, 12u);
  EXPECT_EQ(reader->state().live_events, 2u);
}

TEST_F(PipeFixture, MostNegativeRawValueIsClampedToMinusOne) {
  put(record(JS_EVENT_AXIS, 3, -32768));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(3), -1.0);
}

TEST_F(PipeFixture, ButtonsPressAndRelease) {
  put(record(JS_EVENT_BUTTON, 4, 1));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().button[4]);
  EXPECT_TRUE(reader->state().button_held_live(4));
  put(record(JS_EVENT_BUTTON, 4, 0));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_FALSE(reader->state().button[4]);
  EXPECT_FALSE(reader->state().button_held_live(4));
}

TEST_F(PipeFixture, InitEventsSetStateButDoNotCountAsLivePresses) {
  put(record(JS_EVENT_AXIS | JS_EVENT_INIT, 0, 1000));
  put(record(JS_EVENT_BUTTON | JS_EVENT_INIT, 4, 1));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().axis[0], 1000);
  EXPECT_TRUE(reader->state().button[4]);
  EXPECT_TRUE(reader->state().button_from_init[4]);
  EXPECT_FALSE(reader->state().button_held_live(4));  // held since open: not a deliberate press
  EXPECT_EQ(reader->state().init_events, 2u);
  EXPECT_EQ(reader->state().live_events, 0u);
  // A live release then press makes it live.
  put(record(JS_EVENT_BUTTON, 4, 0));
  put(record(JS_EVENT_BUTTON, 4, 1));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().button_held_live(4));
}

TEST_F(PipeFixture, RecordSplitAcrossWritesIsReassembled) {
  const js_event e = record(JS_EVENT_AXIS, 2, 12345, 77);
  unsigned char bytes[sizeof e];
  std::memcpy(bytes, &e, sizeof e);
  ASSERT_EQ(::write(write_end.get(), bytes, 3), 3);
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().live_events, 0u);  // incomplete: nothing applied yet
  ASSERT_EQ(::write(write_end.get(), bytes + 3, sizeof e - 3), static_cast<ssize_t>(sizeof e - 3));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().axis[2], 12345);
  EXPECT_EQ(reader->state().live_events, 1u);
}

TEST_F(PipeFixture, ManyRecordsAtOnceAreAllConsumed) {
  // More than the reader's internal buffer of 64 records.
  for (int i = 0; i < 200; ++i) put(record(JS_EVENT_AXIS, 0, static_cast<std::int16_t>(i)));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().live_events, 200u);
  EXPECT_EQ(reader->state().axis[0], 199);
}

TEST_F(PipeFixture, UnknownEventTypeIsCountedAndIgnored) {
  put(record(0x04, 0, 5));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().unknown_events, 1u);
  EXPECT_EQ(reader->state().axis[0], 0);
}

TEST_F(PipeFixture, ClosedWriterIsDeviceLost) {
  put(record(JS_EVENT_AXIS, 1, 500));
  write_end.reset();
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_EQ(reader->state().axis[1], 500);  // records before the loss were applied
  EXPECT_EQ(reader->loss_reason(), "end of file");
  // Stays lost.
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
}

TEST(JoystickOpen, MissingPathNamesThePath) {
  auto r = JoystickReader::open("/nonexistent/js9");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "joystick");
  EXPECT_NE(r.error().message.find("/nonexistent/js9"), std::string::npos);
}

TEST(JoystickOpen, RegularFileIsRefused) {
  char path[] = "/tmp/rcss-js-XXXXXX";
  const int fd = ::mkstemp(path);
  ASSERT_GE(fd, 0);
  ::close(fd);
  auto r = JoystickReader::open(path);
  ::unlink(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("not a device"), std::string::npos);
}

TEST(JoystickOpen, ReadErrorOtherThanEofIsDeviceLost) {
  // A write-only fd: read() fails with EBADF, as an unplugged device fails
  // with ENODEV; either way the robot must be stopped.
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  UniqueFd read_end(fds[0]);
  JoystickReader reader(UniqueFd(fds[1]), "write-end");
  EXPECT_EQ(reader.read_available(), JoystickStatus::device_lost);
  EXPECT_EQ(reader.loss_reason(), std::string(std::strerror(EBADF)));
}

}  // namespace
