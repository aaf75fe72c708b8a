// obms's ROS 2 topics read by the other DDS implementation ROS 2 uses
// (Cyclone DDS, Debian's cyclonedds-dev), with types compiled by Cyclone's
// idlc from IDL written from the ROS 2 message definitions
// (tests/ros2/ros2_types.idl): nothing on the reading side is obms's code.
// A real obms (simulator, lock-step clock) drives up the corridor; each
// /odom, /tf and sonar sample must equal the TCP telemetry of the same tick,
// and its stamp must be that tick's control time plus one fixed Unix offset.
#include <gtest/gtest.h>

#include <dds/dds.h>
#include <turbojpeg.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <array>
#include <cstring>
#include <map>
#include <optional>
#include <numbers>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "ros2_types.h"
#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;

// Its own domain per run, so parallel test runs on this host do not meet.
int test_domain() { return 100 + static_cast<int>(::getpid() % 120); }

// Cyclone on loopback only, finding peers by unicast (containers often have
// no multicast on lo).
void configure_cyclone() {
  ::setenv("CYCLONEDDS_URI",
           "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
           "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
           "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>",
           1);
}

std::int64_t stamp_ns(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<std::int64_t>(t.sec) * 1000000000 + t.nanosec;
}
double yaw_deg(const geometry_msgs_msg_dds__Quaternion_& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z)) * 180.0 / std::numbers::pi;
}
double gap_deg(double a, double b) { return std::abs(std::remainder(a - b, 360.0)); }
std::int64_t control_ns(const proto::Telemetry& t) { return static_cast<std::int64_t>(std::llround(t.t_s * 1e9)); }

class Reader {
 public:
  Reader(dds_entity_t participant, const dds_topic_descriptor_t* desc, const char* name, bool reliable,
         bool transient_local = false) {
    topic_ = dds_create_topic(participant, desc, name, nullptr, nullptr);
    EXPECT_GT(topic_, 0) << name << ": " << dds_strretcode(topic_);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT, DDS_SECS(1));
    dds_qset_durability(qos, transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
    reader_ = dds_create_reader(participant, topic_, qos, nullptr);
    dds_delete_qos(qos);
    EXPECT_GT(reader_, 0) << name << ": " << dds_strretcode(reader_);
  }
  /// Whether a sample waits (not taken).
  [[nodiscard]] bool has_data() const {
    std::uint32_t status = 0;
    return dds_get_status_changes(reader_, &status) == DDS_RETCODE_OK && (status & DDS_DATA_AVAILABLE_STATUS) != 0;
  }
  /// How many samples wait (read, not taken: they stay for take()).
  [[nodiscard]] int waiting() const {
    constexpr int kMax = 256;
    void* samples[kMax] = {};
    dds_sample_info_t infos[kMax];
    const dds_return_t n = dds_read(reader_, samples, infos, kMax, kMax);
    if (n > 0) dds_return_loan(reader_, samples, n);
    return n > 0 ? n : 0;
  }
  [[nodiscard]] bool matched() const {
    dds_subscription_matched_status_t s{};
    return dds_get_subscription_matched_status(reader_, &s) == DDS_RETCODE_OK && s.current_count > 0;
  }
  /// Takes every sample now there; `f` sees each valid one.
  template <class T, class F>
  void take(F f) {
    constexpr int kBatch = 64;
    for (;;) {
      void* samples[kBatch] = {};
      dds_sample_info_t infos[kBatch];
      const dds_return_t n = dds_take(reader_, samples, infos, kBatch, kBatch);
      if (n <= 0) return;
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data) f(*static_cast<const T*>(samples[i]));
      }
      dds_return_loan(reader_, samples, n);
    }
  }

 private:
  dds_entity_t topic_ = 0;
  dds_entity_t reader_ = 0;
};

TEST(Ros2CycloneInterop, OdomTfAndSonarEqualTheTcpTelemetryOfTheSameTick) {
  configure_cyclone();
  const int domain = test_domain();
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  Reader odom(participant, &nav_msgs_msg_dds__Odometry__desc, "rt/odom", true);
  Reader tf(participant, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", true);
  Reader tf_static(participant, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf_static", true, true);
  Reader sonar(participant, &sensor_msgs_msg_dds__Range__desc, "rt/sonar/sonar_3", false);

  Config config = testing::sim_lockstep_config(5);
  config.ros2.enabled = true;
  config.ros2.domain_id = domain;
  config.ros2.interfaces = {"127.0.0.1"};
  testing::RunningDaemon d(config);

  // Discovery first, so that no tick is published before the readers match.
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!(odom.matched() && tf.matched() && tf_static.matched() && sonar.matched()) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(odom.matched() && tf.matched() && tf_static.matched() && sonar.matched())
      << "Cyclone did not discover obms's writers on domain " << domain;

  auto c = d.connect(proto::Role::control, "ros2-check");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls) << ls.error().message;
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  // Each side discovers the other on its own: until obms's writers have
  // matched these readers too, volatile samples go nowhere. Idle ticks
  // until one of each kind arrived, then the measured run.
  {
    bool got_odom = false, got_tf = false, got_sonar = false;
    for (int i = 0; i < 400 && !(got_odom && got_tf && got_sonar); ++i) {
      ASSERT_TRUE(cl.step(tick));
      auto t = cl.telemetry_after(tick, 5s);
      ASSERT_TRUE(t) << "no telemetry after tick " << tick;
      tick = t->tick;
      std::this_thread::sleep_for(20ms);
      odom.take<nav_msgs_msg_dds__Odometry_>([&](const auto&) { got_odom = true; });
      tf.take<tf2_msgs_msg_dds__TFMessage_>([&](const auto&) { got_tf = true; });
      sonar.take<sensor_msgs_msg_dds__Range_>([&](const auto&) { got_sonar = true; });
    }
    ASSERT_TRUE(got_odom && got_tf && got_sonar) << "no sample reached Cyclone in 400 ticks";
  }
  ASSERT_TRUE(cl.set_mode("teleop"));
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(cl.step(tick));
  constexpr int kTicks = 40;
  std::vector<proto::Telemetry> ticks;
  for (int i = 0; i < kTicks; ++i) {
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "no telemetry after tick " << tick;
    tick = t->tick;
    ticks.push_back(*t);
    ASSERT_TRUE(cl.drive(3.0, 3.4));  // a gentle left curve: every tick's pose differs
    // Paced by what Cyclone received: obms's publisher keeps the newest 4
    // ticks and drops older ones when it falls behind (ros2/README.md), so
    // stepping the lock-step clock faster than a loaded machine delivers
    // would test that drop, not the messages. The wait is bounded; a sample
    // that never comes shows in the counts below.
    const int before = odom.waiting();
    ASSERT_TRUE(cl.step(tick));
    const auto wait_until = std::chrono::steady_clock::now() + 2s;
    while (odom.waiting() <= before && std::chrono::steady_clock::now() < wait_until) {
      std::this_thread::sleep_for(1ms);
    }
  }
  std::this_thread::sleep_for(1s);  // the last ticks' samples on their way

  // The Unix offset: one fixed value, stamp - control time, for every tick.
  std::optional<std::int64_t> offset;
  auto same_offset = [&offset](std::int64_t stamp, const proto::Telemetry& t) {
    const std::int64_t o = stamp - control_ns(t);
    if (!offset) offset = o;
    return o == *offset;
  };
  // A tick is found by its pose, which only the moving ticks have alone
  // (before the run the robot stood still, and obms published meanwhile).
  auto find_tick = [&ticks](double x, double y) -> const proto::Telemetry* {
    const proto::Telemetry* found = nullptr;
    for (const auto& t : ticks) {
      if (!t.pose || t.pose->x_m != x || t.pose->y_m != y) continue;
      if (found != nullptr || *t.pose == *ticks.front().pose) return nullptr;
      found = &t;
    }
    return found;
  };

  int odom_matched = 0;
  std::map<std::int64_t, const proto::Telemetry*> by_stamp;
  odom.take<nav_msgs_msg_dds__Odometry_>([&](const nav_msgs_msg_dds__Odometry_& m) {
    EXPECT_STREQ(m.header.frame_id, "odom");
    EXPECT_STREQ(m.child_frame_id, "base_link");
    const auto* t = find_tick(m.pose.pose.position.x, m.pose.pose.position.y);
    if (t == nullptr) return;  // a tick before the run (robot still)
    ++odom_matched;
    EXPECT_TRUE(same_offset(stamp_ns(m.header.stamp), *t)) << "tick " << t->tick;
    EXPECT_LT(gap_deg(yaw_deg(m.pose.pose.orientation), t->pose->heading_deg), 1e-9) << "tick " << t->tick;
    by_stamp[stamp_ns(m.header.stamp)] = t;
  });
  EXPECT_GE(odom_matched, kTicks - 4) << "odometry samples matching a tick's pose";
  ASSERT_TRUE(offset);
  // A Unix time of today, not of 1970.
  const auto now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LT(std::abs(now_ns - *offset), std::int64_t{3600} * 1000000000) << "stamps are not wall-clock time";

  int tf_matched = 0;
  tf.take<tf2_msgs_msg_dds__TFMessage_>([&](const tf2_msgs_msg_dds__TFMessage_& m) {
    ASSERT_EQ(m.transforms._length, 2u) << "world -> odom and odom -> base_link";
    const auto& world_odom = m.transforms._buffer[0];
    const auto& odom_base = m.transforms._buffer[1];
    EXPECT_STREQ(world_odom.header.frame_id, "world");
    EXPECT_STREQ(world_odom.child_frame_id, "odom");
    EXPECT_STREQ(odom_base.header.frame_id, "odom");
    EXPECT_STREQ(odom_base.child_frame_id, "base_link");
    const auto it = by_stamp.find(stamp_ns(odom_base.header.stamp));
    if (it == by_stamp.end()) return;
    const proto::Telemetry& t = *it->second;
    ++tf_matched;
    EXPECT_EQ(odom_base.transform.translation.x, t.pose->x_m);
    EXPECT_EQ(odom_base.transform.translation.y, t.pose->y_m);
    // Chaining the two transforms must put base_link on the true pose.
    ASSERT_TRUE(t.truth);
    const double a = yaw_deg(world_odom.transform.rotation) * std::numbers::pi / 180.0;
    const double x = world_odom.transform.translation.x + std::cos(a) * t.pose->x_m - std::sin(a) * t.pose->y_m;
    const double y = world_odom.transform.translation.y + std::sin(a) * t.pose->x_m + std::cos(a) * t.pose->y_m;
    EXPECT_NEAR(x, t.truth->x_m, 1e-9) << "tick " << t.tick;
    EXPECT_NEAR(y, t.truth->y_m, 1e-9) << "tick " << t.tick;
    EXPECT_LT(gap_deg(yaw_deg(world_odom.transform.rotation) + t.pose->heading_deg, t.truth->heading_deg), 1e-6);
  });
  EXPECT_GE(tf_matched, odom_matched) << "/tf samples of a matched tick";

  // Best effort: a lost sample is allowed, a wrong one is not.
  int sonar_matched = 0;
  sonar.take<sensor_msgs_msg_dds__Range_>([&](const sensor_msgs_msg_dds__Range_& m) {
    EXPECT_STREQ(m.header.frame_id, "sonar_3");
    EXPECT_EQ(m.radiation_type, 0);
    const auto it = by_stamp.find(stamp_ns(m.header.stamp));
    if (it == by_stamp.end()) return;
    ++sonar_matched;
    EXPECT_EQ(m.range, static_cast<float>(it->second->sonar_m.at(3))) << "tick " << it->second->tick;
    EXPECT_GT(m.max_range, m.min_range);
  });
  EXPECT_GE(sonar_matched, kTicks / 2) << "sonar_3 samples of a matched tick";

  // /tf_static is latched: base_link -> each sonar frame, sonar 3 straight
  // ahead, though it was written before this reader was discovered.
  int statics = 0;
  for (int i = 0; i < 100 && !tf_static.has_data(); ++i) std::this_thread::sleep_for(50ms);
  tf_static.take<tf2_msgs_msg_dds__TFMessage_>([&](const tf2_msgs_msg_dds__TFMessage_& m) {
    ++statics;
    ASSERT_EQ(m.transforms._length, ticks.front().sonar_m.size());
    const auto& s3 = m.transforms._buffer[3];
    EXPECT_STREQ(s3.header.frame_id, "base_link");
    EXPECT_STREQ(s3.child_frame_id, "sonar_3");
    EXPECT_GT(s3.transform.translation.x, 0.0);
    EXPECT_NEAR(s3.transform.translation.y, 0.0, 1e-12);
  });
  EXPECT_EQ(statics, 1);
  dds_delete(participant);
}


// A Cyclone DDS writer of geometry_msgs/Twist on rt/cmd_vel, as
// teleop_twist_* would publish (reliable).
class TwistWriter {
 public:
  explicit TwistWriter(dds_entity_t participant) {
    topic_ = dds_create_topic(participant, &geometry_msgs_msg_dds__Twist__desc, "rt/cmd_vel", nullptr, nullptr);
    EXPECT_GT(topic_, 0) << dds_strretcode(topic_);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
    writer_ = dds_create_writer(participant, topic_, qos, nullptr);
    dds_delete_qos(qos);
    EXPECT_GT(writer_, 0) << dds_strretcode(writer_);
  }
  [[nodiscard]] bool matched() const {
    dds_publication_matched_status_t s{};
    return dds_get_publication_matched_status(writer_, &s) == DDS_RETCODE_OK && s.current_count > 0;
  }
  void write(double v, double w) {
    geometry_msgs_msg_dds__Twist_ t{};
    t.linear.x = v;
    t.angular.z = w;
    EXPECT_EQ(dds_write(writer_, &t), DDS_RETCODE_OK);
  }

 private:
  dds_entity_t topic_ = 0;
  dds_entity_t writer_ = 0;
};

std::optional<proto::OperatorInfo> operator_of(proto::Client& c) {
  auto st = c.request("status");
  if (!st || (*st)["operator"].is_null()) return std::nullopt;
  return proto::OperatorInfo{(*st)["operator"]["client_id"].get<std::uint64_t>(),
                             (*st)["operator"]["name"].get<std::string>()};
}

// Twists at 20 Hz for `for_s` (real time: the daemon runs the real clock).
void publish(TwistWriter& w, double v, double omega, double for_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(for_s);
  while (std::chrono::steady_clock::now() < end) {
    w.write(v, omega);
    std::this_thread::sleep_for(50ms);
  }
}

TEST(Ros2CycloneInterop, CmdVelDrivesUnderTheLeaseAndTheDeadmanStopsIt) {
  configure_cyclone();
  const int domain = test_domain();
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  TwistWriter cmd_vel(participant);

  Config config = testing::sim_lockstep_config(5);
  config.control.clock = ClockKind::real;  // the deadman counts real silence here
  config.ros2.enabled = true;
  config.ros2.domain_id = domain;
  config.ros2.interfaces = {"127.0.0.1"};
  config.ros2.cmd_vel = true;
  testing::RunningDaemon d(config);

  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!cmd_vel.matched() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(cmd_vel.matched()) << "obms's /cmd_vel reader was not discovered on domain " << domain;

  auto m = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(m) << m.error().message;
  auto& mon = **m;
  ASSERT_TRUE(mon.subscribe(20.0));

  {
    // A person holds the lease: the ROS 2 source is refused, in any mode.
    auto p = d.connect(proto::Role::control, "person");
    ASSERT_TRUE(p) << p.error().message;
    auto& person = **p;
    ASSERT_TRUE(person.set_mode("teleop"));
    publish(cmd_vel, 0.0, 0.0, 0.3);
    publish(cmd_vel, 0.2, 0.0, 0.5);
    const auto op = operator_of(mon);
    ASSERT_TRUE(op);
    EXPECT_EQ(op->name, "person") << "the ROS 2 source took the lease from a person";
    auto t = mon.next_telemetry(2s);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->wheel_cmd_rad_s[0], 0.0) << "a refused twist reached the wheels";
    ASSERT_TRUE(person.request("release"));
  }

  // The lease is free: the first (zero) twist takes it; then it drives.
  publish(cmd_vel, 0.0, 0.0, 0.5);
  const auto op = operator_of(mon);
  ASSERT_TRUE(op) << "the ROS 2 source did not take the free lease";
  EXPECT_EQ(op->name, "ros2");
  publish(cmd_vel, 0.2, 0.0, 1.0);
  mon.clear_telemetry();
  cmd_vel.write(0.2, 0.0);
  auto moving = mon.next_telemetry(2s);
  ASSERT_TRUE(moving);
  ASSERT_TRUE(moving->operator_info);
  EXPECT_EQ(moving->operator_info->name, "ros2");
  EXPECT_EQ(moving->mode, "teleop");
  // 0.2 m/s straight: both wheels at v / r (within the slew limit's reach).
  const double wheel_radius = mon.welcome().wheel_radius_m;
  EXPECT_NEAR(moving->wheel_cmd_rad_s[0], 0.2 / wheel_radius, 1e-6);
  EXPECT_NEAR(moving->wheel_cmd_rad_s[1], 0.2 / wheel_radius, 1e-6);
  EXPECT_FALSE(moving->deadman);
  // 2 m/s is beyond the limit: the wheels get the limit in force, no more.
  publish(cmd_vel, 2.0, 0.0, 1.0);
  mon.clear_telemetry();
  cmd_vel.write(2.0, 0.0);
  auto limited = mon.next_telemetry(2s);
  ASSERT_TRUE(limited);
  ASSERT_GT(2.0 / wheel_radius, mon.welcome().max_wheel_speed_rad_s);
  EXPECT_NEAR(limited->wheel_cmd_rad_s[0], mon.welcome().max_wheel_speed_rad_s, 1e-9);
  EXPECT_NEAR(limited->wheel_cmd_rad_s[1], mon.welcome().max_wheel_speed_rad_s, 1e-9);

  // Silence: within [safety] deadman_s (0.5 s) the wheels are zeroed.
  std::optional<proto::Telemetry> stopped;
  const auto until = std::chrono::steady_clock::now() + 3s;
  while (std::chrono::steady_clock::now() < until) {
    auto t = mon.next_telemetry(1s);
    if (t && t->deadman) {
      stopped = t;
      break;
    }
  }
  ASSERT_TRUE(stopped) << "the deadman did not trip after /cmd_vel fell silent";
  EXPECT_EQ(stopped->wheel_cmd_rad_s[0], 0.0);
  EXPECT_EQ(stopped->wheel_cmd_rad_s[1], 0.0);
  dds_delete(participant);
}


// [ros2] allow_takeover follows the lease keeper's rule for a source with
// no hello: one takeover, by the first twist of a stream; a person who then
// takes the lease back keeps it while the stream goes on, and only a stream
// that starts after silence longer than deadman_s may take it again.
TEST(Ros2CycloneInterop, AllowTakeoverTakesTheLeaseOncePerStreamAndAPersonWhoTakesItBackKeepsIt) {
  configure_cyclone();
  const int domain = test_domain();
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  TwistWriter cmd_vel(participant);

  Config config = testing::sim_lockstep_config(5);
  config.control.clock = ClockKind::real;  // silence is counted in real time
  config.ros2.enabled = true;
  config.ros2.domain_id = domain;
  config.ros2.interfaces = {"127.0.0.1"};
  config.ros2.cmd_vel = true;
  config.ros2.allow_takeover = true;
  config.server.allow_takeover = true;
  testing::RunningDaemon d(config);

  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!cmd_vel.matched() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(50ms);
  ASSERT_TRUE(cmd_vel.matched()) << "obms's /cmd_vel reader was not discovered on domain " << domain;
  auto m = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(m) << m.error().message;
  auto& mon = **m;

  auto first = d.connect(proto::Role::control, "person");
  ASSERT_TRUE(first) << first.error().message;
  ASSERT_TRUE((*first)->set_mode("teleop"));
  ASSERT_EQ(operator_of(mon)->name, "person");

  // A stream starts: its first twist takes the lease over.
  publish(cmd_vel, 0.0, 0.0, 0.5);
  auto op = operator_of(mon);
  ASSERT_TRUE(op);
  EXPECT_EQ(op->name, "ros2") << "the first twist of a stream did not take the lease over";

  // The person takes it back while the stream goes on (20 Hz, well within
  // deadman_s): the lease stays theirs.
  std::atomic<bool> streaming{true};
  std::thread stream([&] {
    while (streaming) {
      cmd_vel.write(0.0, 0.0);
      std::this_thread::sleep_for(50ms);
    }
  });
  auto back = d.connect(proto::Role::control, "person-again", {}, true);
  ASSERT_TRUE(back) << back.error().message;
  std::this_thread::sleep_for(1500ms);  // thirty twists of the same stream
  op = operator_of(mon);
  ASSERT_TRUE(op);
  EXPECT_EQ(op->name, "person-again") << "a twist of the running stream took the lease back from a person";
  streaming = false;
  stream.join();

  // Silence past deadman_s (0.5 s): a new stream, whose first twist may
  // take it over again.
  std::this_thread::sleep_for(std::chrono::duration<double>(config.safety.deadman_s + 0.5));
  publish(cmd_vel, 0.0, 0.0, 0.3);
  op = operator_of(mon);
  ASSERT_TRUE(op);
  EXPECT_EQ(op->name, "ros2") << "a new stream after silence could not take the lease over";
  dds_delete(participant);
}

// The Unix offset of a set of stamps against the ticks' control times: the
// difference most pairs share (one fixed offset for the whole run).
std::optional<std::int64_t> common_offset(const std::vector<std::int64_t>& stamps,
                                          const std::vector<proto::Telemetry>& ticks) {
  std::map<std::int64_t, int> votes;
  for (std::int64_t s : stamps) {
    for (const auto& t : ticks) ++votes[s - control_ns(t)];
  }
  std::optional<std::int64_t> best;
  int n = 0;
  for (const auto& [o, c] : votes) {
    if (c > n) {
      n = c;
      best = o;
    }
  }
  if (n < 2) return std::nullopt;
  return best;
}

TEST(Ros2CycloneInterop, BatteryEqualsTheTcpTelemetryAndTheCameraIsAJpegCapturedOnlyWhileWatched) {
  configure_cyclone();
  const int domain = test_domain();
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  Reader battery(participant, &sensor_msgs_msg_dds__BatteryState__desc, "rt/battery_state", true);
  Reader info(participant, &sensor_msgs_msg_dds__CameraInfo__desc, "rt/camera/camera_info", false);

  Config config = testing::sim_lockstep_config(5);
  config.ros2.enabled = true;
  config.ros2.domain_id = domain;
  config.ros2.interfaces = {"127.0.0.1"};
  config.camera.enabled = true;
  config.camera.backend = "sim";
  testing::RunningDaemon d(config);

  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (!(battery.matched() && info.matched()) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(battery.matched() && info.matched()) << "Cyclone did not discover obms's writers on domain " << domain;

  auto c = d.connect(proto::Role::control, "ros2-check");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls) << ls.error().message;
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  std::vector<proto::Telemetry> ticks;
  auto step = [&] {
    ASSERT_TRUE(cl.step(tick));
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "no telemetry after tick " << tick;
    tick = t->tick;
    ticks.push_back(*t);
  };
  // Until obms's battery writer has matched this reader too.
  for (int i = 0; i < 400 && battery.waiting() == 0; ++i) {
    step();
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_GT(battery.waiting(), 0) << "no /battery_state reached Cyclone in 400 ticks";
  ASSERT_TRUE(ticks.back().battery) << "the simulated robot has a battery";

  // Nobody watches the picture (camera_info alone is no viewer): nothing is
  // captured, so not even a camera_info is written.
  for (int i = 0; i < 20; ++i) {
    step();
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(info.waiting(), 0) << "the camera was captured with no reader of the image";

  ASSERT_TRUE(cl.set_mode("teleop"));
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  {
    // A reader of the image: a viewer. Frames come at [camera] rate_hz in
    // real time, each showing the latest tick's pose.
    Reader image(participant, &sensor_msgs_msg_dds__CompressedImage__desc, "rt/camera/image_raw/compressed", false);
    for (int i = 0; i < 200 && image.waiting() < 3; ++i) {
      step();
      ASSERT_TRUE(cl.drive(2.0, 2.5));
      const int before = battery.waiting();
      const auto wait_until = std::chrono::steady_clock::now() + 2s;
      while (battery.waiting() <= before && std::chrono::steady_clock::now() < wait_until) {
        std::this_thread::sleep_for(1ms);
      }
      std::this_thread::sleep_for(30ms);
    }
    std::this_thread::sleep_for(500ms);

    std::vector<std::int64_t> battery_stamps;
    std::vector<sensor_msgs_msg_dds__BatteryState_> batteries;
    battery.take<sensor_msgs_msg_dds__BatteryState_>([&](const sensor_msgs_msg_dds__BatteryState_& m) {
      battery_stamps.push_back(stamp_ns(m.header.stamp));
      batteries.push_back(m);
      EXPECT_STREQ(m.header.frame_id, "base_link");
      EXPECT_TRUE(m.present);
      EXPECT_TRUE(std::isnan(m.charge)) << "charge [A h] is not in telemetry";
      EXPECT_EQ(m.cell_voltage._length, 0u);
    });
    const auto offset = common_offset(battery_stamps, ticks);
    ASSERT_TRUE(offset) << "no fixed Unix offset between /battery_state stamps and the ticks";
    std::map<std::int64_t, const proto::Telemetry*> by_ns;
    for (const auto& t : ticks) by_ns[control_ns(t)] = &t;
    int matched = 0;
    for (const auto& m : batteries) {
      const auto it = by_ns.find(stamp_ns(m.header.stamp) - *offset);
      if (it == by_ns.end() || !it->second->battery) continue;
      const proto::BatteryInfo& b = *it->second->battery;
      ++matched;
      ASSERT_TRUE(b.voltage_v && b.current_a && b.charge);
      EXPECT_EQ(m.voltage, static_cast<float>(*b.voltage_v)) << "tick " << it->second->tick;
      EXPECT_EQ(m.current, static_cast<float>(-*b.current_a)) << "ROS: negative while discharging";
      EXPECT_EQ(m.percentage, static_cast<float>(*b.charge));
      if (b.temperature_c) {
        EXPECT_EQ(m.temperature, static_cast<float>(*b.temperature_c));
      }
      EXPECT_EQ(m.power_supply_status, *b.current_a > 0 ? 2 : 1) << "DISCHARGING while the loads draw";
      EXPECT_EQ(m.power_supply_health, b.level == "ok" ? 1 : 0);
    }
    EXPECT_GE(matched, static_cast<int>(batteries.size()) - 1) << "/battery_state samples equal to a tick's telemetry";
    EXPECT_GE(matched, 10);

    // The images: JPEGs of the camera's size, each stamped with a tick's
    // time (the tick whose pose it shows).
    std::set<std::int64_t> image_stamps;
    int images = 0;
    image.take<sensor_msgs_msg_dds__CompressedImage_>([&](const sensor_msgs_msg_dds__CompressedImage_& m) {
      ++images;
      EXPECT_STREQ(m.format, "jpeg");
      EXPECT_STREQ(m.header.frame_id, "camera");
      image_stamps.insert(stamp_ns(m.header.stamp));
      EXPECT_EQ(by_ns.count(stamp_ns(m.header.stamp) - *offset), 1u) << "an image stamp that is no tick's time";
      tjhandle dec = tjInitDecompress();
      int w = 0, h = 0, sub = 0, space = 0;
      ASSERT_EQ(tjDecompressHeader3(dec, m.data._buffer, m.data._length, &w, &h, &sub, &space), 0) << tjGetErrorStr();
      EXPECT_EQ(w, 320);
      EXPECT_EQ(h, 240);
      std::vector<unsigned char> rgb(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 3);
      ASSERT_EQ(tjDecompress2(dec, m.data._buffer, m.data._length, rgb.data(), w, 0, h, TJPF_RGB, 0), 0);
      tjDestroy(dec);
      // A rendered corridor, not a blank frame: the picture has more than one shade.
      EXPECT_NE(std::count(rgb.begin(), rgb.end(), rgb[0]), static_cast<std::ptrdiff_t>(rgb.size()));
    });
    EXPECT_GE(images, 3);
    int infos = 0;
    info.take<sensor_msgs_msg_dds__CameraInfo_>([&](const sensor_msgs_msg_dds__CameraInfo_& m) {
      ++infos;
      EXPECT_EQ(image_stamps.count(stamp_ns(m.header.stamp)), 1u) << "a camera_info without its image";
      EXPECT_EQ(m.width, 320u);
      EXPECT_EQ(m.height, 240u);
      EXPECT_STREQ(m.distortion_model, "plumb_bob");
      EXPECT_EQ(m.d._length, 5u);
      // The simulated lens: 60 degree horizontal field of view.
      EXPECT_NEAR(m.k[0], 160.0 / std::tan(std::numbers::pi / 6.0), 1e-6);
      EXPECT_EQ(m.k[2], 160.0);
      EXPECT_EQ(m.k[5], 120.0);
      EXPECT_EQ(m.k[8], 1.0);
      EXPECT_EQ(m.p[0], m.k[0]);
    });
    EXPECT_GE(infos, 1);
  }
  dds_delete(participant);
}

std::array<std::uint8_t, 16> guid_bytes(const dds_guid_t& g) {
  std::array<std::uint8_t, 16> out{};
  std::memcpy(out.data(), g.v, 16);
  return out;
}
std::array<std::uint8_t, 16> gid_guid(const rmw_dds_common_msg_dds__Gid_& g) {
  std::array<std::uint8_t, 16> out{};
  std::memcpy(out.data(), g.data, 16);
  return out;
}

TEST(Ros2CycloneInterop, RosDiscoveryInfoNamesTheNodeWithTheGidsDdsDiscovered) {
  configure_cyclone();
  const int domain = test_domain();
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0) << dds_strretcode(participant);
  // As rmw reads it: reliable, transient local (it was written before this
  // reader was discovered).
  Reader graph(participant, &rmw_dds_common_msg_dds__ParticipantEntitiesInfo__desc, "ros_discovery_info", true, true);
  const dds_entity_t pubs = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, nullptr, nullptr);
  const dds_entity_t subs = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSSUBSCRIPTION, nullptr, nullptr);
  const dds_entity_t parts = dds_create_reader(participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
  ASSERT_GT(pubs, 0);
  ASSERT_GT(subs, 0);
  ASSERT_GT(parts, 0);

  Config config = testing::sim_lockstep_config(5);
  config.ros2.enabled = true;
  config.ros2.domain_id = domain;
  config.ros2.interfaces = {"127.0.0.1"};
  config.ros2.cmd_vel = true;  // a reader in the node too
  testing::RunningDaemon d(config);

  for (int i = 0; i < 400 && graph.waiting() == 0; ++i) std::this_thread::sleep_for(50ms);
  std::optional<rmw_dds_common_msg_dds__Gid_> part_gid;
  std::set<std::array<std::uint8_t, 16>> writer_gids, reader_gids;
  int nodes = 0;
  graph.take<rmw_dds_common_msg_dds__ParticipantEntitiesInfo_>([&](const rmw_dds_common_msg_dds__ParticipantEntitiesInfo_& m) {
    part_gid = m.gid;
    nodes = static_cast<int>(m.node_entities_info_seq._length);
    for (std::uint32_t n = 0; n < m.node_entities_info_seq._length; ++n) {
      const auto& node = m.node_entities_info_seq._buffer[n];
      EXPECT_STREQ(node.node_namespace, "/");
      EXPECT_STREQ(node.node_name, "obms");
      for (std::uint32_t k = 0; k < node.writer_gid_seq._length; ++k) {
        writer_gids.insert(gid_guid(node.writer_gid_seq._buffer[k]));
        for (int b = 16; b < 24; ++b) EXPECT_EQ(node.writer_gid_seq._buffer[k].data[b], 0) << "a GID's tail is zero";
      }
      for (std::uint32_t k = 0; k < node.reader_gid_seq._length; ++k) {
        reader_gids.insert(gid_guid(node.reader_gid_seq._buffer[k]));
      }
    }
  });
  ASSERT_TRUE(part_gid) << "no ros_discovery_info sample in 20 s";
  EXPECT_EQ(nodes, 1);
  const auto participant_guid = gid_guid(*part_gid);

  // What DDS discovery itself says of that participant's endpoints.
  std::set<std::array<std::uint8_t, 16>> dds_writers, dds_readers, dds_participants;
  std::set<std::string> writer_topics;
  std::string cmd_vel_type;
  auto drain = [&] {
    constexpr int kBatch = 32;
    for (dds_entity_t r : {pubs, subs}) {
      void* samples[kBatch] = {};
      dds_sample_info_t infos[kBatch];
      for (dds_return_t n; (n = dds_take(r, samples, infos, kBatch, kBatch)) > 0;) {
        for (int i = 0; i < n; ++i) {
          if (!infos[i].valid_data) continue;
          const auto* e = static_cast<const dds_builtintopic_endpoint_t*>(samples[i]);
          if (guid_bytes(e->participant_key) != participant_guid) continue;
          if (std::string(e->topic_name) == "ros_discovery_info") continue;  // the graph's own, in no node
          if (r == pubs) {
            dds_writers.insert(guid_bytes(e->key));
            writer_topics.insert(e->topic_name);
          } else {
            dds_readers.insert(guid_bytes(e->key));
            if (std::string(e->topic_name) == "rt/cmd_vel") cmd_vel_type = e->type_name;
          }
        }
        dds_return_loan(r, samples, n);
      }
    }
    void* samples[kBatch] = {};
    dds_sample_info_t infos[kBatch];
    for (dds_return_t n; (n = dds_take(parts, samples, infos, kBatch, kBatch)) > 0;) {
      for (int i = 0; i < n; ++i) {
        if (infos[i].valid_data) {
          dds_participants.insert(guid_bytes(static_cast<const dds_builtintopic_participant_t*>(samples[i])->key));
        }
      }
      dds_return_loan(parts, samples, n);
    }
  };
  for (int i = 0; i < 200 && (dds_writers.size() < writer_gids.size() || dds_readers.size() < reader_gids.size() ||
                              dds_participants.count(participant_guid) == 0);
       ++i) {
    drain();
    std::this_thread::sleep_for(50ms);
  }
  drain();
  EXPECT_EQ(dds_participants.count(participant_guid), 1u) << "the GID is not a participant DDS discovered";
  EXPECT_FALSE(writer_gids.empty());
  EXPECT_EQ(writer_gids, dds_writers) << "the node's writers are not the participant's DDS writers";
  EXPECT_EQ(reader_gids, dds_readers) << "the node's readers are not the participant's DDS readers";
  EXPECT_EQ(reader_gids.size(), 1u) << "the /cmd_vel reader";
  EXPECT_EQ(cmd_vel_type, "geometry_msgs::msg::dds_::Twist_");
  EXPECT_EQ(writer_topics.count("rt/odom"), 1u);
  dds_delete(participant);
}

}  // namespace
}  // namespace obms
