// DART-style teaching perturbation (issue 11): the Ornstein-Uhlenbeck
// process on its own (bound, autocorrelation, determinism), and through the
// real supervisor on a FakeRobot and a SimClock (only in teleop with
// learning on and a fresh non-neutral command; through the limits; the
// learner and the store get the operator's command), and the [teaching]
// table's strict parsing. Statistical checks use fixed seeds: deterministic.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "learn/model.hpp"
#include "obms/modes/perturbation.hpp"
#include "store/sample.hpp"
#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using testing::Harness;

constexpr std::uint64_t kOperator = 7;
constexpr double kPeriod = 0.05;  // 20 Hz, the default control rate

TeachingConfig teaching(double turn, double tau = 0.3, std::optional<double> max = std::nullopt,
                        std::uint64_t seed = 1) {
  TeachingConfig t;
  t.perturb_turn = turn;
  t.perturb_tau_s = tau;
  t.perturb_max = max;
  t.perturb_seed = seed;
  return t;
}

// --- the process on its own -------------------------------------------------

TEST(TeachingPerturbation, BoundedByPerturbMaxOverALongRun) {
  // sigma 0.5 x 6 = 3 rad/s, bound 0.2 x 6 = 1.2 rad/s: clamped often.
  TeachingPerturbation p(teaching(0.5, 0.3, 0.2), 6.0, 0.05);
  ASSERT_TRUE(p.enabled());
  const double bound = p.bound_rad_s();
  EXPECT_DOUBLE_EQ(bound, 1.2);
  double peak = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const auto d = p.step({2.0, 2.0}, kPeriod);
    ASSERT_TRUE(d);
    EXPECT_EQ(d->left_rad_s, -d->right_rad_s);  // differential: it turns the robot
    ASSERT_LE(std::fabs(d->right_rad_s), bound) << i;
    peak = std::max(peak, std::fabs(d->right_rad_s));
  }
  EXPECT_EQ(peak, bound);  // it does reach the bound (and is clamped there)
}

TEST(TeachingPerturbation, DefaultBoundIsTwoAndAHalfSigmaAtMostHalfTheSpeed) {
  EXPECT_DOUBLE_EQ(teaching(0.1).effective_max(), 0.25);
  EXPECT_DOUBLE_EQ(teaching(0.3).effective_max(), 0.5);  // 0.75 capped
  EXPECT_DOUBLE_EQ(teaching(0.3, 0.3, 0.4).effective_max(), 0.4);
  EXPECT_FALSE(TeachingPerturbation(teaching(0.0), 6.0, 0.05).enabled());
  EXPECT_FALSE(TeachingPerturbation(teaching(0.3, 0.3, 0.0), 6.0, 0.05).enabled());
}

TEST(TeachingPerturbation, StationaryVarianceAndAutocorrelationMatchTau) {
  // sigma 0.1 x 6 = 0.6 rad/s with the bound at 5 sigma: practically
  // unclamped, so the exact OU statistics apply: var = sigma^2 and
  // corr(lag k) = exp(-k dt / tau).
  const double tau = 0.3;
  TeachingPerturbation p(teaching(0.1, tau, 0.5), 6.0, 0.05);
  const int n = 400000;
  std::vector<double> d(n);
  for (int i = 0; i < n; ++i) d[static_cast<std::size_t>(i)] = p.step({2.0, 2.0}, kPeriod)->right_rad_s;
  const int skip = 200;  // starts at 0: let it reach the stationary state
  double mean = 0.0;
  for (int i = skip; i < n; ++i) mean += d[static_cast<std::size_t>(i)];
  mean /= n - skip;
  double var = 0.0;
  for (int i = skip; i < n; ++i) var += (d[static_cast<std::size_t>(i)] - mean) * (d[static_cast<std::size_t>(i)] - mean);
  var /= n - skip;
  EXPECT_NEAR(mean, 0.0, 0.02);
  EXPECT_NEAR(std::sqrt(var), 0.6, 0.6 * 0.03);
  for (int lag : {1, 2, 3, 6, 12}) {
    double c = 0.0;
    for (int i = skip; i + lag < n; ++i) {
      c += (d[static_cast<std::size_t>(i)] - mean) * (d[static_cast<std::size_t>(i + lag)] - mean);
    }
    c /= (n - skip - lag) * var;
    EXPECT_NEAR(c, std::exp(-lag * kPeriod / tau), 0.03) << "lag " << lag;
  }
  // The time constant recovered from the lag-1 correlation.
  double c1 = 0.0;
  for (int i = skip; i + 1 < n; ++i) c1 += (d[static_cast<std::size_t>(i)] - mean) * (d[static_cast<std::size_t>(i + 1)] - mean);
  c1 /= (n - skip - 1) * var;
  EXPECT_NEAR(-kPeriod / std::log(c1), tau, 0.03);
}

TEST(TeachingPerturbation, GaussianHasUnitMomentsAndIsDeterministic) {
  std::mt19937_64 a(42);
  std::mt19937_64 b(42);
  std::optional<double> sa;
  std::optional<double> sb;
  double m1 = 0.0;
  double m2 = 0.0;
  double m4 = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = TeachingPerturbation::gaussian(a, sa);
    ASSERT_EQ(x, TeachingPerturbation::gaussian(b, sb));
    ASSERT_TRUE(std::isfinite(x));
    m1 += x;
    m2 += x * x;
    m4 += x * x * x * x;
  }
  EXPECT_NEAR(m1 / n, 0.0, 0.01);
  EXPECT_NEAR(m2 / n, 1.0, 0.02);
  EXPECT_NEAR(m4 / n, 3.0, 0.1);
}

TEST(TeachingPerturbation, SameSeedSameSequenceOtherSeedAnother) {
  TeachingPerturbation a(teaching(0.3, 0.3, std::nullopt, 9), 6.0, 0.05);
  TeachingPerturbation b(teaching(0.3, 0.3, std::nullopt, 9), 6.0, 0.05);
  TeachingPerturbation c(teaching(0.3, 0.3, std::nullopt, 10), 6.0, 0.05);
  int differ = 0;
  std::vector<double> first;
  for (int i = 0; i < 1000; ++i) {
    const double x = a.step({1.0, 1.0}, kPeriod)->right_rad_s;
    ASSERT_EQ(x, b.step({1.0, 1.0}, kPeriod)->right_rad_s) << i;
    differ += x != c.step({1.0, 1.0}, kPeriod)->right_rad_s ? 1 : 0;
    first.push_back(x);
  }
  EXPECT_GT(differ, 990);
  // configure() restarts the stream from the seed.
  a.configure(teaching(0.3, 0.3, std::nullopt, 9));
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(a.step({1.0, 1.0}, kPeriod)->right_rad_s, first[static_cast<std::size_t>(i)]);
}

TEST(TeachingPerturbation, NeutralCommandIsNeverPerturbedAndResetsTheState) {
  TeachingPerturbation p(teaching(0.3), 6.0, 0.05);
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(p.step({1.0, 1.0}, kPeriod));
  EXPECT_NE(p.state_rad_s(), 0.0);
  EXPECT_FALSE(p.step({0.0, 0.0}, kPeriod));
  EXPECT_FALSE(p.step({0.05, -0.04}, kPeriod));
  EXPECT_EQ(p.state_rad_s(), 0.0);
  EXPECT_TRUE(p.step({0.0, 0.06}, kPeriod));  // just outside the neutral band: teaching
  p.rest();
  EXPECT_EQ(p.state_rad_s(), 0.0);
}

// --- through the supervisor ---------------------------------------------------

bool same(const hal::WheelCommand& a, const hal::WheelCommand& b) {
  return a.left_rad_s == b.left_rad_s && a.right_rad_s == b.right_rad_s;
}

// A replica of the supervisor's limiter (default [safety]) brought to `cmd`.
MotionLimiter replica_at(const Harness& h, const hal::WheelCommand& cmd) {
  MotionLimiter m(true, h.config.safety.max_wheel_speed_rad_s, h.config.safety.max_wheel_accel_rad_s2,
                  h.robot.description().max_wheel_speed_rad_s);
  for (int i = 0; i < 100; ++i) (void)m.apply(cmd, kPeriod);
  return m;
}

// Collects every sample the supervisor offers the store.
struct Samples final : store::SampleSink {
  bool offer(const store::Sample& s) noexcept override {
    all.push_back(s);
    return true;
  }
  std::vector<store::Sample> all;
};

Config teaching_config(double turn, std::uint64_t seed = 1) {
  Config c;
  c.teaching = teaching(turn, 0.3, std::nullopt, seed);
  return c;
}

// Lease, teleop, neutral, learning as asked; `seq` is the next drive seq.
void teach_ready(Harness& h, bool learning, std::uint64_t& seq) {
  h.board.set_lease(kOperator);
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  ASSERT_TRUE(h.drive(kOperator, seq++, 0.0, 0.0));
  h.tick();
  ASSERT_FALSE(h.supervisor->snapshot().neutral_required);
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", learning}})["result"]["learning"], learning);
}

// Two situations with different answers, so the network learns something.
hal::WheelCommand scripted(Harness& h, int i) {
  const bool close = (i / 7) % 2 == 0;
  h.robot.next_frame.sonar_range_m[3] = close ? 0.5 : 2.5;
  h.robot.next_frame.sonar_range_m[1] = 1.0 + 0.01 * (i % 50);
  return close ? hal::WheelCommand{1.0, 3.0} : hal::WheelCommand{3.0, 1.0};
}

TEST(TeachingSupervisor, PerturbedCommandGoesThroughTheLimiterAndTheStoreKeepsTheOperatorsCommand) {
  Samples samples;
  Harness h(teaching_config(0.3), &samples);
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  // A replica of the supervisor's limiter, fed with operator + perturbation.
  MotionLimiter replica = replica_at(h, h.last());
  samples.all.clear();
  int perturbed = 0;
  int differs = 0;
  for (int i = 0; i < 400; ++i) {
    const hal::WheelCommand op = scripted(h, i);
    ASSERT_TRUE(h.drive(kOperator, seq++, op.left_rad_s, op.right_rad_s));
    h.tick();
    const Snapshot& s = h.supervisor->snapshot();
    ASSERT_TRUE(s.operator_cmd);
    ASSERT_TRUE(s.perturbation) << i;
    ++perturbed;
    const hal::WheelCommand want =
        replica.apply({op.left_rad_s + s.perturbation->left_rad_s, op.right_rad_s + s.perturbation->right_rad_s}, kPeriod);
    EXPECT_EQ(h.last().left_rad_s, want.left_rad_s) << i;
    EXPECT_EQ(h.last().right_rad_s, want.right_rad_s) << i;
    EXPECT_EQ(s.wheel_cmd.left_rad_s, want.left_rad_s);
    // The store: label = the operator's command, executed = what the HAL got.
    const store::Sample& row = samples.all.back();
    ASSERT_TRUE(row.operator_cmd);
    EXPECT_EQ(row.operator_cmd->left_rad_s, op.left_rad_s);
    EXPECT_EQ(row.operator_cmd->right_rad_s, op.right_rad_s);
    EXPECT_TRUE(row.learning);
    EXPECT_EQ(row.wheel_cmd.left_rad_s, h.last().left_rad_s);
    EXPECT_EQ(row.wheel_cmd.right_rad_s, h.last().right_rad_s);
    const bool diff = std::fabs(row.wheel_cmd.left_rad_s - op.left_rad_s) > 0.05 ||
                      std::fabs(row.wheel_cmd.right_rad_s - op.right_rad_s) > 0.05;
    differs += diff ? 1 : 0;
  }
  EXPECT_EQ(perturbed, 400);
  EXPECT_GT(differs, 300);  // the robot mostly does not do what the operator said
  EXPECT_TRUE(teaching_json(h.supervisor->snapshot())["active"].get<bool>());
}

TEST(TeachingSupervisor, TheLearnerIsTrainedOnTheOperatorsCommandNotThePerturbedOne) {
  // Same frames and operator commands, with and without the perturbation:
  // the networks must be identical bit for bit.
  Harness with(teaching_config(0.5));
  Harness without(teaching_config(0.0));
  std::uint64_t seq_w = 1;
  std::uint64_t seq_o = 1;
  teach_ready(with, true, seq_w);
  teach_ready(without, true, seq_o);
  int perturbed = 0;
  for (int i = 0; i < 300; ++i) {
    const hal::WheelCommand op = scripted(with, i);
    (void)scripted(without, i);
    ASSERT_TRUE(with.drive(kOperator, seq_w++, op.left_rad_s, op.right_rad_s));
    ASSERT_TRUE(without.drive(kOperator, seq_o++, op.left_rad_s, op.right_rad_s));
    with.tick();
    without.tick();
    perturbed += with.supervisor->snapshot().perturbation ? 1 : 0;
    EXPECT_FALSE(without.supervisor->snapshot().perturbation);
  }
  EXPECT_EQ(perturbed, 300);
  EXPECT_GT(with.learner->units(), 0u);
  EXPECT_EQ(with.learner->observations(), without.learner->observations());
  auto a = learn::model_to_string(with.learner->model());
  auto b = learn::model_to_string(without.learner->model());
  ASSERT_TRUE(a);
  ASSERT_TRUE(b);
  EXPECT_EQ(*a, *b);
  // ... while the robots were driven differently.
  ASSERT_EQ(with.robot.writes().size(), without.robot.writes().size());
  int different = 0;
  for (std::size_t i = 0; i < with.robot.writes().size(); ++i) {
    different += same(with.robot.writes()[i], without.robot.writes()[i]) ? 0 : 1;
  }
  EXPECT_GT(different, 250);
}

// What is learned is what the wheels got (issue 28): an operator who asks
// for more than the speed limit, or for a jump the slew limit spreads over
// several ticks, teaches the clipped, slew-limited command, not the stick's.
// Learning that the robot should do 7.5 rad/s where it can do 6 would make
// the network's outputs saturate and its errors never shrink.
Config keep_every_sample(double turn) {
  Config c = teaching_config(turn);
  c.learning.ran = learn::RanParams::teach();
  c.learning.ran.select_distance = 0.0;  // every observation kept, one per tick
  return c;
}

// Beyond the limit, then jumps far larger than one tick's slew step.
hal::WheelCommand beyond_the_limits(int i) {
  switch ((i / 10) % 3) {
    case 0: return {7.5, 7.5};
    case 1: return {-2.0, 4.0};
    default: return {5.0, -6.5};
  }
}

TEST(TeachingSupervisor, TheLearnerIsTrainedOnTheClippedSlewLimitedCommandTheWheelsGot) {
  Harness h(keep_every_sample(0.0));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  const std::size_t d = h.learner->network_inputs();
  const double full = h.config.safety.max_wheel_speed_rad_s;  // the outputs' range: +-full is +-1
  std::vector<hal::WheelCommand> wheels;
  int beyond = 0;
  for (int i = 0; i < 300; ++i) {
    (void)scripted(h, i);  // varied frames
    const hal::WheelCommand op = beyond_the_limits(i);
    ASSERT_TRUE(h.drive(kOperator, seq++, op.left_rad_s, op.right_rad_s));
    h.tick();
    wheels.push_back(h.last());
    beyond += same(h.last(), op) ? 0 : 1;
  }
  EXPECT_GT(beyond, 150);  // the limits did change most commands
  const learn::RanState st = h.learner->model().network.state();
  const std::size_t row = d + 2;
  ASSERT_EQ(st.samples.size() % row, 0u);
  const std::size_t kept = st.samples.size() / row;
  ASSERT_GE(kept, wheels.size());
  // The last 300 kept samples are these ticks, in order.
  for (std::size_t i = 0; i < wheels.size(); ++i) {
    const double* y = &st.samples[(kept - wheels.size() + i) * row + d];
    EXPECT_DOUBLE_EQ(y[0] * full, wheels[i].left_rad_s) << i;
    EXPECT_DOUBLE_EQ(y[1] * full, wheels[i].right_rad_s) << i;
  }
}

TEST(TeachingSupervisor, TargetCommandLearnsTheCommandAsSentAsBeforeIssue28) {
  Config c = keep_every_sample(0.0);
  c.learning.target_limited = false;  // [learning] target = "command"
  Harness h(c);
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  const std::size_t d = h.learner->network_inputs();
  const double full = h.config.safety.max_wheel_speed_rad_s;
  std::vector<hal::WheelCommand> sent;
  for (int i = 0; i < 90; ++i) {
    (void)scripted(h, i);
    sent.push_back(beyond_the_limits(i));
    ASSERT_TRUE(h.drive(kOperator, seq++, sent.back().left_rad_s, sent.back().right_rad_s));
    h.tick();
  }
  const learn::RanState st = h.learner->model().network.state();
  const std::size_t row = d + 2;
  const std::size_t kept = st.samples.size() / row;
  ASSERT_GE(kept, sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    const double* y = &st.samples[(kept - sent.size() + i) * row + d];
    // The normalisation clamps the outputs' range: 7.5 rad/s reads as +1.
    EXPECT_DOUBLE_EQ(y[0], std::clamp(sent[i].left_rad_s / full, -1.0, 1.0)) << i;
    EXPECT_DOUBLE_EQ(y[1], std::clamp(sent[i].right_rad_s / full, -1.0, 1.0)) << i;
  }
}

TEST(TeachingSupervisor, WithAPerturbationTheTargetIsTheOperatorsCommandThroughTheLimitsAlone) {
  Harness h(keep_every_sample(0.5));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  const std::size_t d = h.learner->network_inputs();
  const double full = h.config.safety.max_wheel_speed_rad_s;
  // The limits on the operator's commands alone, from where teaching began.
  MotionLimiter alone = replica_at(h, h.last());
  std::vector<hal::WheelCommand> want;
  int perturbed = 0;
  for (int i = 0; i < 300; ++i) {
    (void)scripted(h, i);
    const hal::WheelCommand op = beyond_the_limits(i);
    ASSERT_TRUE(h.drive(kOperator, seq++, op.left_rad_s, op.right_rad_s));
    h.tick();
    perturbed += same(h.last(), alone.apply(op, kPeriod)) ? 0 : 1;
    want.push_back(alone.apply(op, 0.0));  // the same value again (no time: no slew)
  }
  EXPECT_GT(perturbed, 250);  // the wheels got something else
  const learn::RanState st = h.learner->model().network.state();
  const std::size_t row = d + 2;
  const std::size_t kept = st.samples.size() / row;
  ASSERT_GE(kept, want.size());
  for (std::size_t i = 0; i < want.size(); ++i) {
    const double* y = &st.samples[(kept - want.size() + i) * row + d];
    EXPECT_DOUBLE_EQ(y[0] * full, want[i].left_rad_s) << i;
    EXPECT_DOUBLE_EQ(y[1] * full, want[i].right_rad_s) << i;
  }
}

// Issue 28: [learning] progress_m adds the distance driven since the run
// began as the last network input: measured wheel speeds integrated over
// the frames' times, from 0 at each entry into a moving mode.
TEST(TeachingSupervisor, TheDistanceDrivenIsAnInputFromZeroAtEveryRun) {
  Config c = keep_every_sample(0.0);
  c.learning.progress_m = 10.0;
  Harness h(c);
  const std::size_t sonars = h.robot.description().sonars.size();
  ASSERT_EQ(h.learner->network_inputs(), sonars + 1);
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  const double r = h.robot.description().wheel_radius_m;
  h.robot.next_frame.wheel_speed_rad_s = {2.0, 3.0};  // 2.5 rad/s on average
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 3.0));
    h.tick();
  }
  // 40 ticks of 0.05 s at 2.5 r m/s (the first frame of the run starts the clock).
  EXPECT_NEAR(h.learner->distance_m(), 2.5 * r * 0.05 * 40, 2.5 * r * 0.05 * 1.01);
  // The kept sample's last input is that distance, scaled over [0, 10] m to [-1, 1].
  const learn::RanState st = h.learner->model().network.state();
  const std::size_t row = sonars + 1 + 2;
  const double last_input = st.samples[st.samples.size() - row + sonars];
  EXPECT_NEAR(last_input, h.learner->distance_m() / 5.0 - 1.0, 0.01);
  // Idle, then teleop again: a new run starts from 0.
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "idle"}})["type"], "reply");
  h.tick();
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  h.tick();
  EXPECT_LT(h.learner->distance_m(), 2.5 * r * 0.05 * 1.01);
}

TEST(TeachingSupervisor, NeverBeyondTheSpeedAndAccelerationLimits) {
  Harness h(teaching_config(0.5));  // the largest perturbation allowed
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  const double vmax = std::min(h.config.safety.max_wheel_speed_rad_s, h.robot.description().max_wheel_speed_rad_s);
  const double step = h.config.safety.max_wheel_accel_rad_s2 * kPeriod;
  hal::WheelCommand prev = h.last();
  int perturbed = 0;
  for (int i = 0; i < 4000; ++i) {
    // Near full speed, forward and backward, so the perturbation pushes past the limit.
    const double v = (i / 200) % 2 == 0 ? 5.8 : -5.8;
    ASSERT_TRUE(h.drive(kOperator, seq++, v, v));
    h.tick();
    perturbed += h.supervisor->snapshot().perturbation ? 1 : 0;
    const hal::WheelCommand c = h.last();
    ASSERT_LE(std::fabs(c.left_rad_s), vmax + 1e-12) << i;
    ASSERT_LE(std::fabs(c.right_rad_s), vmax + 1e-12) << i;
    ASSERT_LE(std::fabs(c.left_rad_s - prev.left_rad_s), step + 1e-9) << i;
    ASSERT_LE(std::fabs(c.right_rad_s - prev.right_rad_s), step + 1e-9) << i;
    prev = c;
  }
  EXPECT_EQ(perturbed, 4000);
}

TEST(TeachingSupervisor, ZeroOnNeutralCommandsAndWhenLearningIsOff) {
  Harness h(teaching_config(0.3));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 0.0, 0.0));
    h.tick();
    EXPECT_FALSE(h.supervisor->snapshot().perturbation);
    EXPECT_EQ(h.last().left_rad_s, 0.0);
    EXPECT_EQ(h.last().right_rad_s, 0.0);
  }
  ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().perturbation);
  // Learning off: exactly the operator's command through the limits.
  ASSERT_EQ(h.request(kOperator, "set_learning", {{"on", false}})["result"]["learning"], false);
  MotionLimiter replica = replica_at(h, h.last());
  for (int i = 0; i < 60; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.5));
    h.tick();
    EXPECT_FALSE(h.supervisor->snapshot().perturbation);
    EXPECT_TRUE(same(h.last(), replica.apply({2.0, 2.5}, kPeriod))) << i;
  }
  EXPECT_FALSE(teaching_json(h.supervisor->snapshot())["active"].get<bool>());
}

TEST(TeachingSupervisor, DeadmanAndOperatorLostGiveExactlyZero) {
  Harness h(teaching_config(0.3));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
    h.tick();
  }
  ASSERT_TRUE(h.supervisor->snapshot().perturbation);
  // The operator falls silent: the command stays in force until the deadman
  // (and perturbed: it is still fresh), then exactly zero, never perturbed.
  h.ticks(9);
  EXPECT_TRUE(h.supervisor->snapshot().perturbation);
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().deadman);
  for (int i = 0; i < 40; ++i) {
    EXPECT_FALSE(h.supervisor->snapshot().perturbation);
    EXPECT_EQ(h.last().left_rad_s, 0.0);
    EXPECT_EQ(h.last().right_rad_s, 0.0);
    h.tick();
  }
  // A non-neutral command after the stop is refused (neutral first): still
  // zero, unperturbed.
  EXPECT_EQ(h.post(kOperator, seq++, 2.0, 2.0), DriveVerdict::neutral_required);
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().neutral_required);
  EXPECT_FALSE(h.supervisor->snapshot().perturbation);
  EXPECT_EQ(h.last().left_rad_s, 0.0);
  EXPECT_EQ(h.last().right_rad_s, 0.0);
  // Neutral, drive again: perturbed again; then the operator is lost.
  ASSERT_TRUE(h.drive(kOperator, seq++, 0.0, 0.0));
  h.tick();
  ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().perturbation);
  h.board.set_lease(0);
  h.tick();
  EXPECT_EQ(h.supervisor->mode_name(), "idle");
  for (int i = 0; i < 20; ++i) {
    EXPECT_FALSE(h.supervisor->snapshot().perturbation);
    EXPECT_EQ(h.last().left_rad_s, 0.0);
    EXPECT_EQ(h.last().right_rad_s, 0.0);
    h.tick();
  }
}

TEST(TeachingSupervisor, NeverInAutonomousNotEvenInAnIntervention) {
  Harness h(teaching_config(0.3));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  for (int i = 0; i < 200; ++i) {
    const hal::WheelCommand op = scripted(h, i);
    ASSERT_TRUE(h.drive(kOperator, seq++, op.left_rad_s, op.right_rad_s));
    h.tick();
  }
  ASSERT_GT(h.learner->units(), 0u);
  ASSERT_EQ(h.request(kOperator, "set_mode", {{"mode", "autonomous"}})["result"]["mode"], "autonomous");
  h.ticks(15);  // the network drives
  EXPECT_FALSE(h.supervisor->snapshot().intervention);
  EXPECT_FALSE(h.supervisor->snapshot().perturbation);
  MotionLimiter replica = replica_at(h, h.last());
  for (int i = 0; i < 40; ++i) {  // an intervention with learning on: learned, not perturbed
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 1.0));
    h.tick();
    const Snapshot& s = h.supervisor->snapshot();
    ASSERT_TRUE(s.intervention);
    EXPECT_FALSE(s.perturbation);
    EXPECT_TRUE(same(h.last(), replica.apply({2.0, 1.0}, kPeriod))) << i;
  }
}

TEST(TeachingSupervisor, SameSeedSamePerturbationSequence) {
  auto run = [](std::uint64_t seed) {
    Harness h(teaching_config(0.3, seed));
    std::uint64_t seq = 1;
    teach_ready(h, true, seq);
    std::vector<double> out;
    for (int i = 0; i < 200; ++i) {
      const hal::WheelCommand op = scripted(h, i);
      EXPECT_TRUE(h.drive(kOperator, seq++, op.left_rad_s, op.right_rad_s));
      h.tick();
      out.push_back(h.supervisor->snapshot().perturbation ? h.supervisor->snapshot().perturbation->right_rad_s : 0.0);
    }
    return out;
  };
  EXPECT_EQ(run(3), run(3));
  EXPECT_NE(run(3), run(4));
}

TEST(TeachingSupervisor, SetLearningChangesThePerturbationAtRunTime) {
  Harness h(teaching_config(0.0));
  std::uint64_t seq = 1;
  teach_ready(h, true, seq);
  ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
  h.tick();
  EXPECT_FALSE(h.supervisor->snapshot().perturbation);  // off by default

  auto r = h.request(kOperator, "set_learning", {{"on", true}, {"perturb_turn", 0.3}, {"perturb_seed", 5}});
  ASSERT_EQ(r["type"], "reply") << r.dump();
  const auto& t = r["result"]["teaching"];
  EXPECT_EQ(r["result"]["learning"], true);
  EXPECT_EQ(t["perturb_turn"], 0.3);
  EXPECT_EQ(t["perturb_tau_s"], 0.3);
  EXPECT_EQ(t["perturb_max"], 0.5);  // default 2.5 x 0.3, capped at 0.5
  EXPECT_EQ(t["perturb_max_default"], true);
  EXPECT_EQ(t["perturb_seed"], 5);
  EXPECT_EQ(t["max_wheel_speed_rad_s"], 6.0);
  EXPECT_NEAR(t["sigma_rad_s"].get<double>(), 1.8, 1e-12);
  EXPECT_NEAR(t["bound_rad_s"].get<double>(), 3.0, 1e-12);
  EXPECT_EQ(t["enabled"], true);
  ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
  h.tick();
  EXPECT_TRUE(h.supervisor->snapshot().perturbation);

  r = h.request(kOperator, "set_learning", {{"on", true}, {"perturb_max", 0.1}, {"perturb_tau_s", 1.5}});
  ASSERT_EQ(r["type"], "reply") << r.dump();
  EXPECT_EQ(r["result"]["teaching"]["perturb_max"], 0.1);
  EXPECT_EQ(r["result"]["teaching"]["perturb_max_default"], false);
  EXPECT_EQ(r["result"]["teaching"]["perturb_tau_s"], 1.5);
  for (int i = 0; i < 200; ++i) {
    ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
    h.tick();
    ASSERT_LE(std::fabs(h.supervisor->snapshot().perturbation->right_rad_s), 0.6 + 1e-12);
  }
  r = h.request(kOperator, "set_learning", {{"on", true}, {"perturb_max", nullptr}});
  EXPECT_EQ(r["result"]["teaching"]["perturb_max"], 0.5);
  EXPECT_EQ(r["result"]["teaching"]["perturb_max_default"], true);

  // Bad values: bad_field naming the field, and nothing changes (learning included).
  for (const auto& [key, value] : std::vector<std::pair<std::string, proto::Json>>{
           {"perturb_turn", 0.6}, {"perturb_turn", -0.1}, {"perturb_turn", "big"}, {"perturb_tau_s", 0.0},
           {"perturb_tau_s", -1.0}, {"perturb_max", 0.7}, {"perturb_seed", -3}, {"perturb_seed", 1.5}}) {
    auto e = h.request(kOperator, "set_learning", {{"on", false}, {key, value}});
    ASSERT_EQ(e["type"], "error") << key << " " << value.dump();
    EXPECT_EQ(e["error"]["code"], "bad_field") << key;
    EXPECT_NE(e["error"]["message"].get<std::string>().find("set_learning." + key), std::string::npos)
        << e["error"]["message"];
  }
  EXPECT_TRUE(h.supervisor->snapshot().learning);
  EXPECT_EQ(h.supervisor->teaching().settings().perturb_turn, 0.3);
  EXPECT_EQ(h.supervisor->teaching().settings().perturb_tau_s, 1.5);
  EXPECT_EQ(h.request(kOperator, "set_learning", {{"perturb_turn", 0.1}})["error"]["code"], "missing_field");

  // perturb_turn 0 switches it off again.
  r = h.request(kOperator, "set_learning", {{"on", true}, {"perturb_turn", 0.0}});
  EXPECT_EQ(r["result"]["teaching"]["enabled"], false);
  ASSERT_TRUE(h.drive(kOperator, seq++, 2.0, 2.0));
  h.tick();
  EXPECT_FALSE(h.supervisor->snapshot().perturbation);
}

// --- [teaching] in obms.toml ---------------------------------------------------

TEST(TeachingConfigParse, DefaultsAndExplicitValues) {
  auto d = parse_config("", "t.toml");
  ASSERT_TRUE(d) << d.error().message;
  EXPECT_EQ(d->teaching.perturb_turn, 0.0);
  EXPECT_EQ(d->teaching.perturb_tau_s, 0.3);
  EXPECT_FALSE(d->teaching.perturb_max);
  EXPECT_EQ(d->teaching.perturb_seed, 1u);
  auto c = parse_config("[teaching]\nperturb_turn = 0.3\nperturb_tau_s = 0.5\nperturb_max = 0.4\nperturb_seed = 77\n",
                        "t.toml");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->teaching.perturb_turn, 0.3);
  EXPECT_EQ(c->teaching.perturb_tau_s, 0.5);
  ASSERT_TRUE(c->teaching.perturb_max);
  EXPECT_EQ(*c->teaching.perturb_max, 0.4);
  EXPECT_EQ(c->teaching.perturb_seed, 77u);
  auto i = parse_config("[teaching]\nperturb_turn = 0\nperturb_tau_s = 1\n", "t.toml");  // integers are numbers
  ASSERT_TRUE(i) << i.error().message;
  EXPECT_EQ(i->teaching.perturb_tau_s, 1.0);
}

TEST(TeachingConfigParse, BadValuesAndUnknownKeysNameFileTableAndKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"[teaching]\nperturb_sigma = 0.3\n", "[teaching] unknown key 'perturb_sigma'"},
      {"[teaching]\nperturb_turn = 0.6\n", "teaching.perturb_turn"},
      {"[teaching]\nperturb_turn = -0.1\n", "teaching.perturb_turn"},
      {"[teaching]\nperturb_turn = \"0.3\"\n", "teaching.perturb_turn"},
      {"[teaching]\nperturb_tau_s = 0.0\n", "teaching.perturb_tau_s"},
      {"[teaching]\nperturb_tau_s = -2.0\n", "teaching.perturb_tau_s"},
      {"[teaching]\nperturb_tau_s = nan\n", "teaching.perturb_tau_s"},
      {"[teaching]\nperturb_max = 0.75\n", "teaching.perturb_max"},
      {"[teaching]\nperturb_seed = -1\n", "teaching.perturb_seed"},
      {"[teaching]\nperturb_seed = 1.5\n", "teaching.perturb_seed"},
      {"teaching = 3\n", "teaching"},
  };
  for (const auto& [text, key] : cases) {
    auto r = parse_config(text, "bad.toml");
    ASSERT_FALSE(r) << text;
    EXPECT_EQ(r.error().code, "bad_config");
    EXPECT_NE(r.error().message.find("bad.toml"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find(key), std::string::npos) << text << " -> " << r.error().message;
  }
}

TEST(TeachingConfigParse, ShippedConfigRecommendsDartWithTheTeachPreset) {
  // etc/obms.toml ships the project's recommendation (issue 11): the teach
  // preset with DART demonstrations; the compiled-in default stays off.
  auto c = load_config(std::string(OBMS_SOURCE_DIR) + "/etc/obms.toml");
  ASSERT_TRUE(c) << c.error().message;
  TeachingConfig recommended;
  recommended.perturb_turn = 0.45;
  recommended.perturb_tau_s = 0.45;
  EXPECT_EQ(c->teaching.perturb_turn, recommended.perturb_turn);
  EXPECT_EQ(c->teaching.perturb_tau_s, recommended.perturb_tau_s);
  EXPECT_EQ(TeachingConfig{}.perturb_turn, 0.0);
}

}  // namespace
}  // namespace obms
