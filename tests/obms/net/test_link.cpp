// Bad links over real TCP (issue 15): a real daemon, a real client library,
// and obms_test::TcpProxy between them, which holds bytes up (a congested
// link) or black-holes them (a link that died without a FIN). A monitor
// connected directly watches what the robot does.
#include "tests/obms/daemon_fixture.hpp"
#include "tests/support/tcp_proxy.hpp"

#include <cmath>
#include <functional>

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

common::Result<std::unique_ptr<proto::Client>> connect_to(std::uint16_t port, proto::Role role, std::string name) {
  proto::ClientOptions o;
  o.port = port;
  o.role = role;
  o.name = std::move(name);
  o.timeout = 5000ms;
  return proto::Client::connect(o);
}

// Sends a neutral command, then `wheel_rad_s` on both wheels at about
// 20 Hz until the watcher's telemetry satisfies `done` (or 10 s passed).
bool drive_until(proto::Client& driver, proto::Client& watcher, double wheel_rad_s,
                 const std::function<bool(const proto::Telemetry&)>& done) {
  if (!driver.drive(0.0, 0.0)) return false;
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < end) {
    if (!driver.drive(wheel_rad_s, wheel_rad_s)) return false;
    auto t = watcher.next_telemetry(50ms);
    if (t && done(*t)) return true;
  }
  return false;
}

// Waits (at most 10 s) for telemetry saying command `seq` is the last applied.
bool applied(proto::Client& watcher, std::uint64_t seq) {
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < end) {
    auto t = watcher.next_telemetry(100ms);
    if (t && t->seq == seq) return true;
  }
  return false;
}

bool moving(const proto::Telemetry& t) { return t.wheel_cmd_rad_s[0] > 1.0 && t.wheel_cmd_rad_s[1] > 1.0; }
bool stopped(const proto::Telemetry& t) { return t.wheel_cmd_rad_s[0] == 0.0 && t.wheel_cmd_rad_s[1] == 0.0; }

// Bug 7: drive carried no time, so commands a congested link held for 0.4 s
// still moved the robot when they finally arrived.
TEST(LateCommands, DrivesHeldUpOnTheLinkAreRefusedAndDoNotMoveTheRobot) {
  auto config = testing::fake_config();
  config.control.max_command_age_s = 0.25;
  RunningDaemon d(config);
  obms_test::TcpProxy link(d.port());
  auto w = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(w) << w.error().message;
  auto& watcher = **w;
  ASSERT_TRUE(watcher.subscribe(20.0));
  auto c = connect_to(link.port(), proto::Role::control, "driver");
  ASSERT_TRUE(c) << c.error().message;
  auto& driver = **c;
  ASSERT_TRUE(driver.welcome().max_command_age_s);
  EXPECT_DOUBLE_EQ(*driver.welcome().max_command_age_s, 0.25);
  ASSERT_TRUE(driver.set_mode("teleop"));

  // Commands that are not held up move the robot.
  ASSERT_TRUE(drive_until(driver, watcher, 2.0, moving));
  ASSERT_TRUE(drive_until(driver, watcher, 0.0, stopped));
  const std::uint64_t last_on_time = driver.next_seq() - 1;
  ASSERT_TRUE(applied(watcher, last_on_time));

  // The link now holds every byte for 0.4 s: a burst of commands arrives late.
  link.set_delay(400ms);
  watcher.clear_telemetry();
  constexpr int kBurst = 5;
  for (int i = 0; i < kBurst; ++i) ASSERT_TRUE(driver.drive(3.0, 3.0));
  for (int i = 0; i < kBurst; ++i) {
    auto e = driver.wait_event("error", 10s);
    ASSERT_TRUE(e) << "refusal " << i << " of the late burst did not come";
    auto refusal = proto::error_reply_from_json(e->body);
    ASSERT_TRUE(refusal) << e->body.dump();
    EXPECT_EQ(refusal->code, proto::ErrorCode::late_command) << refusal->message;
    EXPECT_NE(refusal->message.find("max_command_age_s"), std::string::npos) << refusal->message;
  }
  // Nothing of the burst reached the wheels: every tick from the burst on,
  // up to one after the last refusal, shows zero wheels and the last
  // command applied is still the one sent before the hold-up.
  auto st = watcher.request("status");
  ASSERT_TRUE(st);
  const auto after_refusals = (*st)["tick"].get<std::uint64_t>();
  for (;;) {
    auto t = watcher.next_telemetry(5s);
    ASSERT_TRUE(t);
    EXPECT_TRUE(stopped(*t)) << "tick " << t->tick << ": wheels " << t->wheel_cmd_rad_s[0] << ", "
                             << t->wheel_cmd_rad_s[1];
    ASSERT_TRUE(t->seq);
    EXPECT_EQ(*t->seq, last_on_time) << "tick " << t->tick << " applied a late command";
    if (t->tick > after_refusals) break;
  }

  // Once the link is quick again, commands move the robot again.
  link.set_delay(0ms);
  EXPECT_TRUE(drive_until(driver, watcher, 2.0, moving));
}

// The lease holder (connected through `link`) and a monitor connected
// directly, on a daemon whose silence timeout is `silence_s`.
struct HolderAndWatcher {
  explicit HolderAndWatcher(double silence_s) : daemon(config(silence_s)), link(daemon.port()) {}
  static Config config(double silence_s) {
    auto c = testing::fake_config();
    c.control.holder_silence_timeout_s = silence_s;
    return c;
  }
  RunningDaemon daemon;
  obms_test::TcpProxy link;
};

std::string holder_name(proto::Client& watcher) {
  auto st = watcher.request("status");
  if (!st || !(*st)["operator"].is_object()) return "";
  return (*st)["operator"]["name"].get<std::string>();
}

// Bug 8, the other half: a holder that is idle but alive is heard through
// the client library's heartbeat and keeps the lease over many timeouts.
TEST(SilentHolder, AnIdleHolderKeepsTheLeaseByItsHeartbeat) {
  HolderAndWatcher h(2.0);
  auto w = h.daemon.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(w) << w.error().message;
  auto& watcher = **w;
  auto a = connect_to(h.link.port(), proto::Role::control, "alice");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE((*a)->welcome().holder_silence_timeout_s);
  EXPECT_DOUBLE_EQ(*(*a)->welcome().holder_silence_timeout_s, 2.0);
  auto granted = watcher.wait_event("lease", 5s);
  ASSERT_TRUE(granted);
  EXPECT_EQ(granted->body["reason"], "granted");
  // Alice sends nothing herself for three timeouts: the lease does not change.
  EXPECT_FALSE(watcher.wait_event("lease", 6s)) << "the heartbeat did not keep the lease";
  EXPECT_EQ(holder_name(watcher), "alice");
}

// Bug 8: the holder's link dies without a FIN. Before, the lease stayed with
// it until TCP gave up (minutes); now it is released after the timeout and a
// second client takes it without takeover.
TEST(SilentHolder, ABlackHoledHolderLosesTheLeaseAndAnotherClientTakesItWithoutTakeover) {
  HolderAndWatcher h(1.0);
  auto w = h.daemon.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(w) << w.error().message;
  auto& watcher = **w;
  auto a = connect_to(h.link.port(), proto::Role::control, "alice");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE((*a)->set_mode("teleop"));
  ASSERT_TRUE(watcher.wait_event("lease", 5s));  // granted to alice
  ASSERT_EQ(holder_name(watcher), "alice");

  // Both of the proxy's sockets stay open; nothing goes through any more.
  h.link.black_hole(true);
  auto lost = watcher.wait_event("lease", 20s);
  ASSERT_TRUE(lost) << "the silent holder kept the lease";
  EXPECT_EQ(lost->body["reason"], "timed_out");
  EXPECT_TRUE(lost->body["operator"].is_null());
  // The lease ending is an operator loss: teleop falls back to idle.
  auto mode = watcher.wait_event("mode", 5s);
  ASSERT_TRUE(mode);
  EXPECT_EQ(mode->body["mode"], "idle");
  EXPECT_EQ(mode->body["reason"], "operator_lost");
  // Alice was not disconnected (no FIN came): she is a monitor now.
  auto st = watcher.request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["clients"]["control"], 0);
  EXPECT_EQ((*st)["clients"]["monitor"], 2);

  // A second operator gets the lease with a plain hello, no takeover.
  auto b = h.daemon.connect(proto::Role::control, "bob", {}, /*takeover=*/false);
  ASSERT_TRUE(b) << b.error().message;
  EXPECT_TRUE((*b)->welcome().lease);
  auto granted = watcher.wait_event("lease", 5s);
  ASSERT_TRUE(granted);
  EXPECT_EQ(granted->body["reason"], "granted");
  EXPECT_EQ(holder_name(watcher), "bob");
}

}  // namespace
}  // namespace obms
