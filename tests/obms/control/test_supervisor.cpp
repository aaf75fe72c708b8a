#include <gtest/gtest.h>

#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using testing::Harness;

constexpr std::uint64_t kOperator = 7;

// Lease held by kOperator, teleop entered, neutral given, then one command.
void drive_ready(Harness& h) {
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
  h.tick();
  ASSERT_FALSE(h.supervisor->snapshot().neutral_required);
}

TEST(Supervisor, StartsIdleWithWheelsAtZero) {
  Harness h;
  ASSERT_TRUE(h.started);
  h.ticks(3);
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.supervisor->ticks(), 3u);
}

TEST(Supervisor, TeleopAppliesCommandWithinAccelerationLimit) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 3.0, 3.0));
  h.tick();
  // 12 rad/s^2 * 0.05 s = 0.6 rad/s per tick from rest.
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  ASSERT_TRUE(h.drive(kOperator, 3, 3.0, 3.0));
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 1.2, 1e-12);
  EXPECT_EQ(h.supervisor->snapshot().last_applied_seq, 3u);
}
}  // namespace
}  // namespace obms

namespace obms {
namespace {

using testing::Harness;

TEST(Safety, DeadmanZeroesWheelsAfterTimeoutWithoutFreshCommand) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 0.6, 0.6));
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  // 0.5 s = 10 ticks at 20 Hz: still in force at exactly 0.5 s, gone after.
  h.ticks(9);
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  EXPECT_FALSE(h.supervisor->snapshot().deadman);
  h.ticks(1);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.last().right_rad_s, 0.0);
  EXPECT_TRUE(h.supervisor->snapshot().deadman);
  EXPECT_EQ(h.supervisor->snapshot().deadman_trips, 1u);
  EXPECT_EQ(h.supervisor->mode_name(), "teleop");
}

TEST(Safety, AfterDeadmanMotionResumesOnlyFromNeutral) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 0.6, 0.6));
  h.ticks(12);  // deadman tripped
  ASSERT_EQ(h.last().left_rad_s, 0.0);
  // A fresh but non-neutral command is refused (not stored, so never applied).
  EXPECT_EQ(h.post(kOperator, 3, 2.0, 2.0), DriveVerdict::neutral_required);
  h.ticks(3);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_TRUE(h.supervisor->snapshot().neutral_required);
  ASSERT_TRUE(h.drive(kOperator, 4, 0.0, 0.0));
  h.tick();
  EXPECT_FALSE(h.supervisor->snapshot().neutral_required);
  ASSERT_TRUE(h.drive(kOperator, 5, 2.0, 2.0));
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
}

TEST(Safety, NeutralReplacedBeforeATickStillCounts) {
  Harness h;
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
  ASSERT_TRUE(h.drive(kOperator, 2, 1.0, 1.0));  // same tick
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
}

TEST(Safety, EnteringTeleopNeedsNeutralFirst) {
  Harness h;
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  EXPECT_EQ(h.post(kOperator, 1, 2.0, 2.0), DriveVerdict::neutral_required);
  h.ticks(3);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_TRUE(h.supervisor->snapshot().neutral_required);
}

TEST(Safety, OperatorLostZeroesAtOnceAndFallsBackToIdle) {
  Harness h;
  drive_ready(h);
  for (std::uint64_t s = 2; s < 12; ++s) {
    ASSERT_TRUE(h.drive(kOperator, s, 4.0, 4.0));
    h.tick();
  }
  ASSERT_GT(h.last().left_rad_s, 3.0);
  h.board.set_lease(0);  // disconnected
  h.tick();
  EXPECT_EQ(h.last().left_rad_s, 0.0);  // not slewed down: zero in the same tick
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_EQ(h.supervisor->snapshot().mode_reason, ModeReason::operator_lost);
}

TEST(Safety, StaleAndOutOfOrderCommandsAreDropped) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 5, 0.6, 0.6));
  EXPECT_FALSE(h.drive(kOperator, 5, 3.0, 3.0));   // replay of the same seq
  EXPECT_FALSE(h.drive(kOperator, 4, -3.0, -3.0)); // older
  EXPECT_FALSE(h.drive(99, 6, 3.0, 3.0));          // not the lease holder
  h.tick();
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  EXPECT_EQ(h.supervisor->snapshot().last_applied_seq, 5u);
  // A new lease starts a new sequence.
  h.board.set_lease(kOperator);
  EXPECT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
}

TEST(Safety, BumperLatchesEstopUntilExplicitReset) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 0.6, 0.6));
  h.tick();
  h.robot.next_frame.bumper_bits = 0b010;
  ASSERT_TRUE(h.drive(kOperator, 3, 0.6, 0.6));
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "estop");
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_TRUE(h.robot.estop_latched());
  // Still pressed: reset refused. Released: still latched until reset.
  EXPECT_EQ(h.request(kOperator, "reset")["error"]["code"], "bumper_pressed");
  h.robot.next_frame.bumper_bits = 0;
  h.ticks(5);
  EXPECT_EQ(h.supervisor->mode_name(), "estop");
  EXPECT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kOperator, "reset")["result"]["mode"], "idle");
  EXPECT_FALSE(h.robot.estop_latched());
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
}

TEST(Safety, SpeedAndAccelerationLimitsAreOnByDefault) {
  Harness h;
  EXPECT_TRUE(h.config.safety.limits_enabled);
  drive_ready(h);
  for (std::uint64_t s = 2; s < 40; ++s) {
    ASSERT_TRUE(h.drive(kOperator, s, 100.0, -100.0));
    h.tick();
    ASSERT_LE(std::fabs(h.last().left_rad_s), 6.0 + 1e-12);
  }
  EXPECT_NEAR(h.last().left_rad_s, 6.0, 1e-12);
  EXPECT_NEAR(h.last().right_rad_s, -6.0, 1e-12);
  const auto& w = h.robot.writes();
  for (std::size_t i = 1; i < w.size(); ++i) {
    EXPECT_LE(std::fabs(w[i].left_rad_s - w[i - 1].left_rad_s), 0.6 + 1e-9) << i;
  }
}

TEST(Safety, HalFaultStopsAndReportsUntilReset) {
  Harness h;
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 0.6, 0.6));
  h.tick();
  const auto writes_before = h.robot.writes().size();
  h.robot.inject_status = hal::Status::error;
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "fault");
  EXPECT_FALSE(h.supervisor->snapshot().fault.empty());
  EXPECT_EQ(h.supervisor->snapshot().faults, 1u);
  EXPECT_TRUE(h.robot.estop_latched());
  EXPECT_EQ(h.robot.writes().size(), writes_before);  // the board refuses; power is cut
  EXPECT_EQ(h.request(kOperator, "reset")["error"]["code"], "hal_fault");
  h.robot.inject_status = hal::Status::ok;
  EXPECT_EQ(h.request(kOperator, "reset")["result"]["mode"], "idle");
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  EXPECT_TRUE(h.supervisor->snapshot().fault.empty());
}

TEST(Modes, IllegalAndUnknownTransitionsAreRefused) {
  Harness h;
  h.board.set_lease(kOperator);
  h.tick();
  EXPECT_EQ(h.request(kOperator, "set_mode", {{"mode", "warp"}})["error"]["code"], "bad_field");
  EXPECT_EQ(h.request(kOperator, "set_mode", {{"mode", "fault"}})["error"]["code"], "illegal_transition");
  EXPECT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["error"]["code"], "no_model");
  EXPECT_EQ(h.request(99, "set_mode", {{"mode", "teleop"}})["error"]["code"], "forbidden");
  EXPECT_EQ(h.request(kOperator, "sim_place", {{"x", 0}, {"y", 0}, {"heading_deg", 0}})["error"]["code"],
            "not_simulated");
  EXPECT_EQ(h.request(kOperator, "lockstep", {{"enable", true}})["error"]["code"], "not_lockstep");
}

TEST(Modes, TeleopLearnsAndAutonomousDrivesWithInterventions) {
  Harness h;
  drive_ready(h);
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", true}})["result"]["learning"], true);
  std::uint64_t seq = 2;
  for (int i = 0; i < 40; ++i) {
    // Two situations, two answers (every output differs, as the paper's
    // allocation test needs): obstacle ahead -> turn left, clear -> turn right.
    const bool close = i % 2 == 0;
    h.robot.next_frame.sonar_range_m[3] = close ? 0.5 : 2.5;
    ASSERT_TRUE(h.drive(kOperator, seq++, close ? 1.0 : 3.0, close ? 3.0 : 1.0));
    h.tick();
  }
  EXPECT_GT(h.learner->units(), 0u);
  EXPECT_GT(h.learner->observations(), 30u);
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["result"]["mode"], "autonomous");
  h.robot.next_frame.sonar_range_m[3] = 2.5;
  h.ticks(12);  // operator silent: the network drives
  const auto& s = h.supervisor->snapshot();
  ASSERT_TRUE(s.learner_out);
  EXPECT_FALSE(s.intervention);
  EXPECT_GT(h.last().left_rad_s, h.last().right_rad_s + 0.5);  // learned: clear ahead -> turn right
  const auto units = h.learner->units();
  const auto obs = h.learner->observations();
  ASSERT_TRUE(h.drive(kOperator, seq++, -1.0, 1.0));  // intervention
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().intervention);
  EXPECT_EQ(h.learner->observations(), obs + 1);  // the correction was learned
  EXPECT_GE(h.learner->units(), units);
  h.ticks(12);  // intervention ends after the deadman time; the network resumes
  EXPECT_FALSE(h.supervisor->snapshot().intervention);
  EXPECT_EQ(h.supervisor->mode_name(), "autonomous");
}

TEST(Limits, DiffDriveConversionRoundTrips) {
  // v = 0.4 m/s, w = 1 rad/s, r = 0.08 m, b = 0.4 m: v_l = 0.2, v_r = 0.6 m/s.
  const auto w = body_to_wheels(0.4, 1.0, 0.08, 0.4);
  EXPECT_NEAR(w.left_rad_s, 2.5, 1e-12);
  EXPECT_NEAR(w.right_rad_s, 7.5, 1e-12);
  const auto b = wheels_to_body(w, 0.08, 0.4);
  EXPECT_NEAR(b[0], 0.4, 1e-12);
  EXPECT_NEAR(b[1], 1.0, 1e-12);
}

TEST(Limits, NanTargetBecomesZero) {
  MotionLimiter l(true, 6.0, 12.0, 8.0);
  const auto c = l.apply({std::nan(""), 1.0}, 0.05);
  EXPECT_EQ(c.left_rad_s, 0.0);
  EXPECT_NEAR(c.right_rad_s, 0.6, 1e-12);
}

TEST(Config, UnknownKeysAndBadValuesAreNamed) {
  auto bad_key = parse_config("[safety]\ndeadman = 0.5\n", "test.toml");
  ASSERT_FALSE(bad_key);
  EXPECT_NE(bad_key.error().message.find("test.toml: [safety] unknown key 'deadman'"), std::string::npos)
      << bad_key.error().message;
  auto bad_type = parse_config("[control]\nrate_hz = \"fast\"\n", "test.toml");
  ASSERT_FALSE(bad_type);
  EXPECT_NE(bad_type.error().message.find("control.rate_hz"), std::string::npos);
  auto good = parse_config("[control]\nrate_hz = 50\nclock = \"lockstep\"\n[learning.ran]\neta = 0.2\n", "t");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ(good->control.rate_hz, 50.0);
  EXPECT_EQ(good->learning.ran.eta, 0.2);
}

TEST(Config, ShippedConfigParsesAndValidates) {
  auto c = load_config(std::string(OBMS_SOURCE_DIR) + "/etc/obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_TRUE(validate(*c)) << validate(*c).error().message;
  // The shipped learner is the teach preset, as is (issue 11).
  EXPECT_EQ(c->learning.preset, "teach");
  EXPECT_EQ(c->learning.ran, learn::RanParams::teach());
  EXPECT_FALSE(c->learning.mirror);
}

TEST(Config, PresetFirstThenSingleValuesWhateverTheirOrder) {
  // toml++ iterates keys in order; "eta" sorts before "preset", and must
  // still override the preset's eta.
  auto c = parse_config("[learning.ran]\neta = 0.07\npreset = \"teach\"\n", "t");
  ASSERT_TRUE(c) << c.error().message;
  learn::RanParams want = learn::RanParams::teach();
  want.eta = 0.07;
  EXPECT_EQ(c->learning.ran, want);
  auto paper = parse_config("[learning.ran]\npreset = \"paper\"\n", "t");
  ASSERT_TRUE(paper) << paper.error().message;
  EXPECT_EQ(paper->learning.ran, learn::RanParams::paper());
  auto bad = parse_config("[learning.ran]\npreset = \"fewshot\"\n", "bad.toml");
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().message.find("learning.ran.preset"), std::string::npos) << bad.error().message;
  EXPECT_NE(bad.error().message.find("teach"), std::string::npos) << bad.error().message;
  auto mirror_compass = parse_config("[learning]\nmirror = true\ninputs = \"sonar+compass\"\n", "t");
  ASSERT_TRUE(mirror_compass) << mirror_compass.error().message;
  hal::RobotDescription robot;
  // With a compass the mirror is the world reflected about its x axis: the
  // sonars swap as without it, the raw angle (input 7) keeps its place and
  // changes sign.
  auto m = Learner::mirror_for(robot, mirror_compass->learning);
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->inputs, (std::vector<std::uint32_t>{6, 5, 4, 3, 2, 1, 0, 7}));
  EXPECT_EQ(m->negate_inputs, (std::vector<std::uint32_t>{7}));
  EXPECT_TRUE(learn::validate_mirror(*m, 8, 2).ok());
  // As sin/cos (inputs 7 and 8): the sine changes sign, the cosine does not.
  mirror_compass->learning.compass_sincos = true;
  auto sincos = Learner::mirror_for(robot, mirror_compass->learning);
  ASSERT_TRUE(sincos) << sincos.error().message;
  EXPECT_EQ(sincos->inputs, (std::vector<std::uint32_t>{6, 5, 4, 3, 2, 1, 0, 7, 8}));
  EXPECT_EQ(sincos->negate_inputs, (std::vector<std::uint32_t>{7}));
  EXPECT_TRUE(learn::validate_mirror(*sincos, 9, 2).ok());
  mirror_compass->learning.compass = false;
  mirror_compass->learning.compass_sincos = false;
  auto ok = Learner::mirror_for(robot, mirror_compass->learning);
  ASSERT_TRUE(ok) << ok.error().message;
  EXPECT_EQ(ok->inputs, (std::vector<std::uint32_t>{6, 5, 4, 3, 2, 1, 0}));
  EXPECT_EQ(ok->outputs, (std::vector<std::uint32_t>{1, 0}));
  EXPECT_TRUE(ok->negate_inputs.empty());
  robot.sonars[0].angle_deg = -80;  // no partner at +80
  auto asym = Learner::mirror_for(robot, mirror_compass->learning);
  ASSERT_FALSE(asym);
  EXPECT_NE(asym.error().message.find("not symmetric"), std::string::npos) << asym.error().message;
}

// [learning] compass_reference = "start": the compass input is the heading
// minus the heading of the run's first frame. A run starts when the robot
// leaves idle; teleop <-> autonomous (a correction) goes on measuring from
// the same heading.
TEST(Learning, TheCompassFromTheStartIsMeasuredFromEachRunsFirstFrame) {
  Config c;
  c.learning.compass = true;  // raw angle: the input is the wrapped difference / 180
  c.learning.compass_from_start = true;
  Harness h(c);
  ASSERT_TRUE(h.started);
  const auto compass_input = [&] {
    std::array<double, kMaxInputs + 1> x{};
    const std::size_t d = h.learner->normalised_inputs(h.robot.next_frame, x);
    EXPECT_EQ(d, h.learner->network_inputs());
    return d == 0 ? 99.0 : x[d - 1] * 180.0;
  };
  EXPECT_EQ(std::string(h.learner->model().normalization.inputs().back().name), "compass_from_start_deg");
  h.robot.next_frame.compass_heading_deg = 100.0;
  drive_ready(h);  // idle -> teleop at heading 100
  // The run's first frame, though nothing has been learned or predicted yet.
  EXPECT_EQ(h.learner->compass_references(), 1u);
  EXPECT_EQ(h.learner->compass_reference_deg(), 100.0);
  h.robot.next_frame.compass_heading_deg = 115.0;  // turned before learning is switched on
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", true}})["result"]["learning"], true);
  std::uint64_t seq = 2;
  for (int i = 0; i < 20; ++i) {
    h.robot.next_frame.sonar_range_m[3] = i % 2 == 0 ? 0.5 : 2.5;
    ASSERT_TRUE(h.drive(kOperator, seq++, i % 2 == 0 ? 1.0 : 3.0, i % 2 == 0 ? 3.0 : 1.0));
    h.tick();
  }
  EXPECT_EQ(h.learner->compass_reference_deg(), 100.0);
  EXPECT_EQ(h.learner->compass_references(), 1u);
  h.robot.next_frame.compass_heading_deg = 130.0;
  EXPECT_NEAR(compass_input(), 30.0, 1e-9);
  h.robot.next_frame.compass_heading_deg = -170.0;  // 90 deg further round: wrapped, not -270
  EXPECT_NEAR(compass_input(), 90.0, 1e-9);

  // teleop -> autonomous continues the run.
  ASSERT_GT(h.learner->units(), 0u);
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["result"]["mode"], "autonomous");
  h.ticks(3);
  EXPECT_EQ(h.learner->compass_reference_deg(), 100.0);
  EXPECT_EQ(h.learner->compass_references(), 1u);

  // Back to idle and out again: a new run, measured from its own start.
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "idle"}})["result"]["mode"], "idle");
  h.tick();
  h.robot.next_frame.compass_heading_deg = -170.0;
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["result"]["mode"], "autonomous");
  h.tick();
  EXPECT_EQ(h.learner->compass_reference_deg(), -170.0);
  EXPECT_EQ(h.learner->compass_references(), 2u);
  EXPECT_NEAR(compass_input(), 0.0, 1e-9);
  h.robot.next_frame.compass_heading_deg = 150.0;
  EXPECT_NEAR(compass_input(), -40.0, 1e-9);

  // The paper's reference is the world's: the input is the compass itself.
  LearningConfig world_reference;
  world_reference.compass = true;
  Learner plain(h.robot.description(), world_reference, 6.0);
  plain.begin_run();
  std::array<double, 2> out{};
  h.robot.next_frame.compass_heading_deg = 130.0;
  (void)plain.predict(h.robot.next_frame, out);
  EXPECT_EQ(plain.compass_references(), 0u);
  std::array<double, kMaxInputs + 1> x{};
  const std::size_t d = plain.normalised_inputs(h.robot.next_frame, x);
  ASSERT_GT(d, 0u);
  EXPECT_NEAR(x[d - 1] * 180.0, 130.0, 1e-9);
  EXPECT_EQ(std::string(plain.model().normalization.inputs().back().name), "compass_deg");
}

TEST(Supervisor, NewHoldersRequestsAreNotUndoneByTheLeaseChange) {
  Harness h;
  drive_ready(h);
  // The operator goes and another client takes the lease between two ticks,
  // then asks for teleop before the next tick runs.
  constexpr std::uint64_t kNext = kOperator + 1;
  h.board.set_lease(kNext);
  ASSERT_EQ(h.request(kNext, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  h.tick();
  EXPECT_EQ(h.supervisor->snapshot().mode.view(), "teleop");
}

// Issue 33: a drive written when it arrives, between ticks (real clock;
// ControlLoop::run_real calls write_on_arrival when a drive wakes it). Here
// the SimClock stands in for the real one: the test moves it to the instant
// the drive arrives and makes the calls the loop would make at that instant.

using namespace std::chrono_literals;

// Counts the samples offered to the store: one per tick, none per arrival write.
class CountingSink final : public store::SampleSink {
 public:
  bool offer(const store::Sample&) noexcept override {
    ++offered;
    return true;
  }
  std::size_t offered = 0;
};

// The loop's calls between ticks, `dt` after the previous instant.
void between_ticks(Harness& h, common::Duration dt) {
  h.clock.advance(dt);
  h.supervisor->process_requests();
  (void)h.supervisor->write_on_arrival();
}

// The loop's calls at a tick, `dt` after the previous instant.
void tick_after(Harness& h, common::Duration dt) {
  h.clock.advance(dt);
  h.supervisor->process_requests();
  h.supervisor->tick();
}

TEST(ArrivalWrite, ADriveBetweenTicksIsWrittenAtOnceSlewedByTheTimeElapsed) {
  Harness h;
  drive_ready(h);
  const std::size_t writes = h.robot.writes().size();
  ASSERT_TRUE(h.drive(kOperator, 2, 3.0, 3.0));  // ... 20 ms after the tick: no tick yet
  between_ticks(h, 20ms);
  ASSERT_EQ(h.robot.writes().size(), writes + 1);
  // 12 rad/s^2 over the 20 ms since the tick's write: 0.24 rad/s, not a whole period's 0.6.
  EXPECT_NEAR(h.last().left_rad_s, 0.24, 1e-12);
  EXPECT_NEAR(h.last().right_rad_s, 0.24, 1e-12);
  EXPECT_EQ(h.supervisor->snapshot().last_applied_seq, 2u);
  // The tick 30 ms later goes on from there: 0.24 + 12 x 0.03 = 0.6, exactly
  // where it would be without the arrival write (one period's acceleration).
  tick_after(h, 30ms);
  EXPECT_NEAR(h.last().left_rad_s, 0.6, 1e-12);
  // And a tick after a tick slews by one period again.
  ASSERT_TRUE(h.drive(kOperator, 3, 3.0, 3.0));
  tick_after(h, 50ms);
  EXPECT_NEAR(h.last().left_rad_s, 1.2, 1e-12);
}

TEST(ArrivalWrite, TheSpeedLimitAppliesBetweenTicksToo) {
  Config c;
  c.safety.max_wheel_speed_rad_s = 2.0;
  c.safety.max_wheel_accel_rad_s2 = 1000.0;  // the clip, not the slew, is what bounds this one
  Harness h(c);
  drive_ready(h);
  ASSERT_TRUE(h.drive(kOperator, 2, 9.0, -9.0));
  between_ticks(h, 25ms);
  EXPECT_EQ(h.last().left_rad_s, 2.0);
  EXPECT_EQ(h.last().right_rad_s, -2.0);
}

TEST(ArrivalWrite, TheTicksKeepTheirScheduleAndSampleOncePerTick) {
  CountingSink sink;
  Harness h({}, &sink);
  drive_ready(h);
  const std::uint64_t tick0 = h.supervisor->ticks();
  const common::Duration t0 = h.supervisor->snapshot().t;
  const std::size_t samples0 = sink.offered;
  const std::size_t writes0 = h.robot.writes().size();
  std::uint64_t seq = 2;
  // Three periods, each with two drives arriving between its ticks.
  for (int k = 1; k <= 3; ++k) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 1.0, 1.0));
    between_ticks(h, 10ms);
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
    between_ticks(h, 15ms);
    // An arrival write is no tick: the published tick and its time stay.
    EXPECT_EQ(h.supervisor->ticks(), tick0 + static_cast<std::uint64_t>(k - 1));
    tick_after(h, 25ms);
    EXPECT_EQ(h.supervisor->ticks(), tick0 + static_cast<std::uint64_t>(k));
    EXPECT_EQ(h.supervisor->snapshot().t, t0 + k * 50ms);  // one period apart, no drift
  }
  EXPECT_EQ(sink.offered, samples0 + 3);  // one sample per tick, none per arrival write
  EXPECT_EQ(h.robot.writes().size(), writes0 + 3 * 3);  // per period: two arrival writes, the tick's
}

TEST(ArrivalWrite, AFloodOfDrivesIsOneWritePerChangeAndRateBounded) {
  Harness h;
  drive_ready(h);
  h.clock.advance(10ms);
  for (std::uint64_t seq = 2; seq < 50; ++seq) ASSERT_TRUE(h.drive(kOperator, seq, 0.1, 0.1));
  const std::size_t writes = h.robot.writes().size();
  // The loop is woken once for all of them, and writes the latest once.
  EXPECT_FALSE(h.supervisor->write_on_arrival().has_value());
  EXPECT_EQ(h.robot.writes().size(), writes + 1);
  EXPECT_FALSE(h.supervisor->write_on_arrival().has_value());  // nothing new: no second write
  EXPECT_EQ(h.robot.writes().size(), writes + 1);
  // A change 1 ms after that write waits out the rest of the write gap.
  h.clock.advance(1ms);
  ASSERT_TRUE(h.drive(kOperator, 50, 0.2, 0.2));
  const auto wait = h.supervisor->write_on_arrival();
  ASSERT_TRUE(wait.has_value());
  EXPECT_EQ(*wait, Supervisor::kMinWriteGap - 1ms);
  EXPECT_EQ(h.robot.writes().size(), writes + 1);
  h.clock.advance(*wait);
  EXPECT_FALSE(h.supervisor->write_on_arrival().has_value());
  EXPECT_EQ(h.robot.writes().size(), writes + 2);
}

TEST(ArrivalWrite, NotInForceBetweenTicksWhatIsNotInForceAtATick) {
  Harness h;
  h.board.set_lease(kOperator);
  h.tick();
  // Idle takes no drive: nothing is written between ticks either.
  const std::size_t writes = h.robot.writes().size();
  ASSERT_TRUE(h.drive(kOperator, 1, 0.0, 0.0));
  between_ticks(h, 10ms);
  EXPECT_EQ(h.robot.writes().size(), writes);
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  // Teleop entered: latched until a neutral command newer than the stop.
  // The blackboard refuses a non-neutral one; a neutral one counts at once.
  EXPECT_EQ(h.post(kOperator, 2, 1.0, 1.0), DriveVerdict::neutral_required);
  ASSERT_TRUE(h.drive(kOperator, 3, 0.0, 0.0));
  between_ticks(h, 10ms);
  EXPECT_FALSE(h.supervisor->snapshot().neutral_required);
  ASSERT_TRUE(h.drive(kOperator, 4, 1.0, 1.0));
  between_ticks(h, 10ms);
  // Slewed over the 30 ms since the last write, the tick's (the neutral
  // command found the wheels at zero already and wrote nothing).
  EXPECT_NEAR(h.last().left_rad_s, 12.0 * 0.03, 1e-12);
  // Estop between ticks: nothing more is written on arrival.
  ASSERT_EQ(h.request(kOperator, "estop")["type"], "reply");
  const std::size_t stopped = h.robot.writes().size();
  ASSERT_TRUE(h.drive(kOperator, 5, 0.0, 0.0));
  between_ticks(h, 10ms);
  EXPECT_EQ(h.robot.writes().size(), stopped);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
}

TEST(ArrivalWrite, ALostOperatorIsZeroedAtOnceAndTheZeroIsStampedWhenWritten) {
  Harness h;
  drive_ready(h);
  for (std::uint64_t s = 2; s < 12; ++s) {
    ASSERT_TRUE(h.drive(kOperator, s, 4.0, 4.0));
    h.tick();
  }
  ASSERT_GT(h.last().left_rad_s, 3.0);
  const common::Duration tick_t = h.supervisor->snapshot().t;
  // The link drops 7 ms after the tick: the loop is woken by the lease
  // change, and the zero is written then, not at the next tick.
  h.clock.advance(7ms);
  h.board.set_lease(0);
  h.supervisor->process_requests();
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.last().right_rad_s, 0.0);
  Snapshot published;
  h.board.latest(published);
  EXPECT_EQ(published.wheel_cmd.left_rad_s, 0.0);
  ASSERT_TRUE(published.wheel_cmd_t.has_value());
  EXPECT_EQ(*published.wheel_cmd_t, tick_t + 7ms);
  // The next tick writes zero again; the zero is still dated from the loss.
  tick_after(h, 43ms);
  EXPECT_EQ(h.supervisor->snapshot().t, tick_t + 50ms);
  ASSERT_TRUE(h.supervisor->snapshot().wheel_cmd_t.has_value());
  EXPECT_EQ(*h.supervisor->snapshot().wheel_cmd_t, tick_t + 7ms);
}

TEST(ArrivalWrite, ABlackboardDriveWakesTheRealClocksLoopOnlyOncePerPendingChange) {
  Blackboard board;
  ASSERT_EQ(board.set_lease(kOperator), 1u);
  board.wait_for_input(0ns);  // the lease change's wake-up, taken
  // Off (the lock-step loop): a drive is for the next tick, no wake-up.
  ASSERT_EQ(board.post_drive(kOperator, 1, {}, 0ns, true), DriveVerdict::accepted);
  EXPECT_FALSE(board.take_drive_arrival());
  board.set_wake_on_drive(true);
  for (std::uint64_t seq = 2; seq < 20; ++seq) {
    ASSERT_EQ(board.post_drive(kOperator, seq, {}, 0ns, true), DriveVerdict::accepted);
  }
  // Pending: the wait returns at once (not at the deadline, 5 s on), and
  // the eighteen drives are one arrival.
  board.wait_for_input_until(std::chrono::steady_clock::now() + 5s);
  EXPECT_TRUE(board.take_drive_arrival());
  EXPECT_FALSE(board.take_drive_arrival());
  // A refused drive wakes nobody.
  EXPECT_EQ(board.post_drive(kOperator, 5, {}, 0ns, true), DriveVerdict::stale);
  EXPECT_FALSE(board.take_drive_arrival());
}

}  // namespace
}  // namespace obms
