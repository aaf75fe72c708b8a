// The stop output (issue 28, [learning] stop_output): a learner taught a
// drive towards a wall that ends with the operator holding the robot still
// there commands zero at that scene, while the two wheel outputs alone
// (the paper's network) blend the held-still samples into a slower drive.
// Fixed jitter, no clocks: deterministic.

#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "obms/learner.hpp"

namespace obms {
namespace {

constexpr double kMaxWheel = 6.0;

LearningConfig teach_config(bool stop, std::size_t neighbours = 0) {
  LearningConfig c;
  c.preset = "teach";
  c.ran = learn::RanParams::teach();
  c.reserve_units = 512;
  c.stop_output = stop;
  c.stop_neighbours = neighbours;
  return c;
}

// The paper's seven sonars at a front wall `front_m` ahead in a corridor
// 0.8 m either side; `jitter` in [-1, 1] moves every reading by 2 cm
// (the sonar noise of a repeated pass).
hal::SensorFrame scene(double front_m, double jitter, std::int64_t tick) {
  hal::SensorFrame f;
  f.t = common::Duration{tick * 50'000'000};
  f.sonar_count = 7;
  const std::array<double, 7> angles{-90, -60, -30, 0, 30, 60, 90};
  for (std::size_t i = 0; i < 7; ++i) {
    const double a = std::abs(angles[i]) * 3.14159265358979 / 180.0;
    const double side = a > 1e-9 ? 0.8 / std::sin(a) : 1e9;
    const double ahead = std::cos(a) > 1e-9 ? front_m / std::cos(a) : 1e9;
    f.sonar_range_m[i] = std::min({side, ahead, 3.0}) + 0.02 * jitter;
  }
  return f;
}

// Three demonstrations: drive from 3 m to 0.6 m before the wall at 3 rad/s,
// then the stick is neutral and held for 40 ticks (2 s); then the refit.
void teach(Learner& learner) {
  std::int64_t tick = 0;
  learn::StepInfo info;
  for (int demo = 0; demo < 3; ++demo) {
    learner.begin_run();
    for (double front = 3.0; front > 0.6; front -= 0.0075) {  // 0.3 m/s at 20 Hz
      const double jitter = std::sin(0.7 * static_cast<double>(tick) + demo);
      ASSERT_TRUE(learner.learn(scene(front, jitter, tick++), {3.0, 3.0}, info));
    }
    for (int hold = 0; hold < 40; ++hold) {
      const double jitter = std::sin(0.7 * static_cast<double>(tick) + demo);
      ASSERT_TRUE(learner.learn(scene(0.6, jitter, tick++), {0.0, 0.0}, info));
    }
  }
  ASSERT_TRUE(learner.consolidate());
}

TEST(StopOutput, TargetIsOneOnlyForANeutralCommand) {
  EXPECT_EQ(stop_target({0.0, 0.0}, 0.05), 1.0);
  EXPECT_EQ(stop_target({0.05, -0.04}, 0.05), 1.0);
  EXPECT_EQ(stop_target({0.06, 0.0}, 0.05), 0.0);
  EXPECT_EQ(stop_target({1.0, -1.0}, 0.05), 0.0);  // turning on the spot is not holding still
}

TEST(StopOutput, NetworkTrainedOnAHeldStopCommandsZeroThere) {
  const hal::RobotDescription robot;
  Learner learner(robot, teach_config(true), kMaxWheel);
  teach(learner);
  ASSERT_TRUE(learner.has_stop_output());

  learner.begin_run();
  std::array<double, 2> out{};
  ASSERT_TRUE(learner.predict(scene(2.5, 0.3, 100000), out));  // far from the wall: drive
  EXPECT_FALSE(learner.stop_engaged()) << "stop value " << learner.stop_value();
  EXPECT_GT(out[0], 1.5);
  EXPECT_GT(out[1], 1.5);

  ASSERT_TRUE(learner.predict(scene(0.6, -0.4, 100001), out));  // where the operator held still
  EXPECT_TRUE(learner.stop_engaged()) << "stop value " << learner.stop_value();
  EXPECT_GT(learner.stop_value(), 0.5);
  EXPECT_EQ(out[0], 0.0);
  EXPECT_EQ(out[1], 0.0);
}

TEST(StopOutput, NearestNeighbourVoteCommandsZeroThere) {
  const hal::RobotDescription robot;
  Learner learner(robot, teach_config(true, 10), kMaxWheel);
  teach(learner);
  learner.begin_run();
  std::array<double, 2> out{};
  ASSERT_TRUE(learner.predict(scene(2.5, 0.3, 100000), out));
  EXPECT_EQ(learner.stop_value(), 0.0);
  EXPECT_GT(out[0], 1.5);
  ASSERT_TRUE(learner.predict(scene(0.6, -0.4, 100001), out));
  EXPECT_EQ(learner.stop_value(), 1.0);
  EXPECT_EQ(out[0], 0.0);
  EXPECT_EQ(out[1], 0.0);
  // Latched for the run, released when the next run begins.
  ASSERT_TRUE(learner.predict(scene(2.5, 0.3, 100002), out));
  EXPECT_TRUE(learner.stop_engaged());
  learner.begin_run();
  ASSERT_TRUE(learner.predict(scene(2.5, 0.3, 100003), out));
  EXPECT_FALSE(learner.stop_engaged());
}

TEST(StopOutput, WithoutItTheWheelsBlendTheStopIntoASlowerDrive) {
  // The paper's two outputs, the same demonstrations: at the held-still
  // scene the wheels are not commanded zero (the failure issue 28 measured:
  // the robot slows and drives on).
  const hal::RobotDescription robot;
  Learner learner(robot, teach_config(false), kMaxWheel);
  teach(learner);
  EXPECT_FALSE(learner.has_stop_output());
  std::array<double, 2> out{};
  ASSERT_TRUE(learner.predict(scene(0.6, -0.4, 100001), out));
  EXPECT_GT(std::abs(out[0]) + std::abs(out[1]), 0.1);
}

}  // namespace
}  // namespace obms
