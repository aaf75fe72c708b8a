// The evdev reader and its teleop fed through a real pipe(2): struct
// input_event records as the kernel's evdev interface delivers them (issue
// 15). A pipe has no EVIOCGABS, so the axis ranges come from EvdevOptions,
// the same seam rcss uses for a FIFO.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <optional>
#include <vector>

#include "tests/rcss/teleop_test_config.hpp"
#include "rcss/evdev.hpp"
#include "rcss/joystick_teleop.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using common::UniqueFd;
using rcss::EvdevReader;
using rcss::EvdevState;
using rcss::JoystickStatus;

input_event record(std::uint16_t type, std::uint16_t code, std::int32_t value, long usec = 0) {
  input_event e{};
  e.input_event_sec = 0;
  e.input_event_usec = usec;
  e.type = type;
  e.code = code;
  e.value = value;
  return e;
}
input_event syn() { return record(EV_SYN, SYN_REPORT, 0); }

struct EvdevPipe : ::testing::Test {
  void SetUp() override { open_with({}); }
  void open_with(const rcss::EvdevOptions& options) {
    int fds[2];
    ASSERT_EQ(::pipe(fds), 0);
    write_end.reset(fds[1]);
    reader.emplace(UniqueFd(fds[0]), "test-pipe", options);
  }
  void put(const input_event& e) {
    ASSERT_EQ(::write(write_end.get(), &e, sizeof e), static_cast<ssize_t>(sizeof e));
  }
  void put_bytes(const void* data, std::size_t n) {
    ASSERT_EQ(::write(write_end.get(), data, n), static_cast<ssize_t>(n));
  }
  UniqueFd write_end;
  std::optional<EvdevReader> reader;
};

TEST_F(EvdevPipe, EmptyPipeIsNotAnErrorAndStartsCentredAndReleased) {
  EXPECT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().frames, 0u);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_Y), 0.0);
  EXPECT_FALSE(reader->state().button[BTN_TL]);
  // -32768..32767 is centred between -1 and 0: a resting stick at either is 0.
  put(record(EV_ABS, ABS_Y, -1));
  put(record(EV_ABS, ABS_X, 1));
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_Y), 0.0);
  EXPECT_GT(reader->state().axis_normalised(ABS_X), 0.0);
}

TEST_F(EvdevPipe, ChangesApplyOnlyAtSynReport) {
  put(record(EV_ABS, ABS_Y, -32768));
  put(record(EV_KEY, BTN_TL, 1));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_Y), 0.0);  // frame not complete
  EXPECT_FALSE(reader->state().button[BTN_TL]);
  put(record(EV_SYN, SYN_REPORT, 0, 1234));
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_Y), -1.0);
  EXPECT_TRUE(reader->state().button_held_live(BTN_TL));
  EXPECT_EQ(reader->state().frames, 1u);
  EXPECT_EQ(reader->state().last_frame_time_us, 1234);
}

TEST_F(EvdevPipe, AxisRangeFromOptionsScalesAndFlatIsCentre) {
  rcss::EvdevOptions o;
  o.default_axis_range = {0, 255, 10};  // an 8-bit stick, centre 127.5
  o.axis_ranges[ABS_RZ] = {-100, 100, 0};
  open_with(o);
  put(record(EV_ABS, ABS_X, 255));
  put(record(EV_ABS, ABS_Y, 130));  // within flat of the centre
  put(record(EV_ABS, ABS_RZ, -50));
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_X), 1.0);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_Y), 0.0);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_RZ), -0.5);
  put(record(EV_ABS, ABS_X, 400));  // past the advertised range: clamped
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_DOUBLE_EQ(reader->state().axis_normalised(ABS_X), 1.0);
}

TEST_F(EvdevPipe, MscAndOtherInformationalRecordsAreIgnored) {
  put(record(EV_MSC, MSC_SCAN, 0x90004));
  put(record(EV_KEY, BTN_TL, 1));
  put(record(EV_LED, LED_NUML, 1));
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_EQ(reader->state().ignored_events, 2u);
  EXPECT_TRUE(reader->state().button_held_live(BTN_TL));
}

TEST_F(EvdevPipe, AutorepeatKeepsAButtonHeld) {
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  put(record(EV_KEY, BTN_TL, 2));
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().button_held_live(BTN_TL));
}

TEST_F(EvdevPipe, RecordsSplitAcrossWritesAreReassembled) {
  const input_event e = record(EV_KEY, BTN_TL, 1);
  const input_event s = syn();
  unsigned char bytes[2 * sizeof(input_event)];
  std::memcpy(bytes, &e, sizeof e);
  std::memcpy(bytes + sizeof e, &s, sizeof s);
  put_bytes(bytes, 5);
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  put_bytes(bytes + 5, sizeof bytes - 5);
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().button_held_live(BTN_TL));
  EXPECT_EQ(reader->state().frames, 1u);
}

TEST_F(EvdevPipe, EndOfFileIsDeviceLost) {
  write_end.reset();
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_EQ(reader->loss_reason(), "end of file");
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);  // stays lost
}

TEST_F(EvdevPipe, ShortRecordAtEndOfFileIsGarbageNamingTheBytes) {
  const input_event e = record(EV_KEY, BTN_TL, 1);
  put(syn());
  put_bytes(&e, 10);
  write_end.reset();
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_EQ(reader->loss_reason(), "end of file inside a record (10 of " + std::to_string(sizeof(input_event)) +
                                       " bytes after 1 records)");
}

TEST_F(EvdevPipe, UnknownTypeIsGarbageAndStopsReading) {
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  put(record(0x1d, 7, 99));  // no such event type
  put(syn());
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_EQ(reader->loss_reason(),
            "garbage record 3 (unknown event type: type 29 code 7 value 99), not a working evdev device");
}

TEST_F(EvdevPipe, KeyValueOutOfRangeAndCodesOutOfRangeAreGarbage) {
  put(record(EV_KEY, BTN_TL, 7));
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_NE(reader->loss_reason().find("key value not 0, 1 or 2"), std::string::npos) << reader->loss_reason();
  open_with({});
  put(record(EV_ABS, ABS_CNT, 0));
  EXPECT_EQ(reader->read_available(), JoystickStatus::device_lost);
  EXPECT_NE(reader->loss_reason().find("axis code out of range"), std::string::npos) << reader->loss_reason();
}

TEST_F(EvdevPipe, SynDroppedMakesTheStateUnknownUntilTheNextReportAndDemotesHeldButtons) {
  put(record(EV_KEY, BTN_TL, 1));
  put(record(EV_ABS, ABS_Y, -20000));
  put(syn());
  put(record(EV_SYN, SYN_DROPPED, 0));
  put(record(EV_ABS, ABS_Y, 0));  // part of the broken frame: discarded
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_FALSE(reader->state().in_sync);
  EXPECT_EQ(reader->state().drops, 1u);
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().in_sync);
  EXPECT_EQ(reader->state().axis[ABS_Y], -20000);  // last known value kept (a pipe cannot be re-read)
  EXPECT_TRUE(reader->state().button[BTN_TL]);
  EXPECT_FALSE(reader->state().button_held_live(BTN_TL));  // not a deliberate press any more
  put(record(EV_KEY, BTN_TL, 0));
  put(syn());
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  ASSERT_EQ(reader->read_available(), JoystickStatus::ok);
  EXPECT_TRUE(reader->state().button_held_live(BTN_TL));
}

TEST(EvdevOpen, RegularFileIsRefusedNamingThePath) {
  obms_test::TempDir dir;
  const std::string path = dir.file("event3");
  std::ofstream(path) << "x";
  auto r = EvdevReader::open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "joystick");
  EXPECT_NE(r.error().message.find(path), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("/dev/input/eventN"), std::string::npos) << r.error().message;
}

TEST(EvdevOpen, CharacterDeviceThatIsNotEvdevIsRefused) {
  auto r = EvdevReader::open("/dev/null");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("not an evdev node"), std::string::npos) << r.error().message;
}

TEST(EvdevOpen, BadAxisRangeIsRefusedBeforeOpening) {
  rcss::EvdevOptions o;
  o.axis_ranges[ABS_X] = {10, 10, 0};
  auto r = EvdevReader::open("/nonexistent/event0", o);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().message, "evdev axis 0 range: min 10 must be below max 10");
}

// ---- the deadman rules on evdev frames ----

struct EvdevTeleopPipe : EvdevPipe {
  rcss::WheelCommand step() {
    auto observe = [this](const EvdevState& s) { teleop.observe(s); };
    EXPECT_EQ(reader->read_available(observe), JoystickStatus::ok);
    return teleop.update(reader->state());
  }
  rcss::EvdevTeleop teleop{rcss::EvdevBinding{}, rcss::test::teleop_test_config()};
};

TEST_F(EvdevTeleopPipe, DeadmanHeldFromNeutralDrivesAndReleaseStops) {
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  EXPECT_TRUE(step().is_zero());
  put(record(EV_ABS, ABS_Y, -32767));  // up = forward
  put(syn());
  const rcss::WheelCommand moving = step();
  EXPECT_GT(moving.left_rad_s, 6.0);
  EXPECT_DOUBLE_EQ(moving.left_rad_s, moving.right_rad_s);
  put(record(EV_KEY, BTN_TL, 0));  // released, stick still pushed
  put(syn());
  EXPECT_TRUE(step().is_zero());
}

TEST_F(EvdevTeleopPipe, PressAndPushInOneFrameDoesNotArm) {
  put(record(EV_KEY, BTN_TL, 1));
  put(record(EV_ABS, ABS_Y, -32767));
  put(syn());
  EXPECT_TRUE(step().is_zero());
  EXPECT_FALSE(teleop.armed());
}

TEST_F(EvdevTeleopPipe, DeadmanWithoutSynReportIsNotApplied) {
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  (void)step();
  put(record(EV_ABS, ABS_Y, -32767));  // no SYN_REPORT yet
  EXPECT_TRUE(step().is_zero());
}

TEST_F(EvdevTeleopPipe, SynDroppedStopsAndNeedsReleaseCentreAndFreshPress) {
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  put(record(EV_ABS, ABS_Y, -32767));
  put(syn());
  ASSERT_FALSE(step().is_zero());
  put(record(EV_SYN, SYN_DROPPED, 0));
  EXPECT_TRUE(step().is_zero());  // unknown state: stop
  put(syn());
  EXPECT_TRUE(step().is_zero());  // resynced, but the held button is stale
  put(record(EV_ABS, ABS_Y, 0));
  put(syn());
  put(record(EV_KEY, BTN_TL, 0));
  put(syn());
  put(record(EV_KEY, BTN_TL, 1));
  put(syn());
  EXPECT_TRUE(step().is_zero());  // armed, centred
  EXPECT_TRUE(teleop.armed());
  put(record(EV_ABS, ABS_Y, -32767));
  put(syn());
  EXPECT_FALSE(step().is_zero());
}

TEST(EvdevBinding, CodesAreValidated) {
  rcss::EvdevBinding b;
  EXPECT_TRUE(rcss::validate(b).ok());
  b.deadman_button = KEY_CNT;
  EXPECT_FALSE(rcss::validate(b).ok());
  b = {};
  b.angular_axis = b.linear_axis;
  auto r = rcss::validate(b);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("must differ from linear_axis"), std::string::npos);
}

}  // namespace
