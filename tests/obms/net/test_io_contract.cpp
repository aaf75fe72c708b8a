// The io side over real TCP (issue 26's bugs, issue 27's flood): each test
// fails on the code before the LeaseKeeper / ordering / admission changes.
#include "tests/obms/daemon_fixture.hpp"
#include "tests/support/eventually.hpp"

#include <sys/socket.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <unistd.h>

#include "obms/daemon.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;
using proto::Json;

/// Enables lock-step for `cl`; the tick the loop now waits to be stepped
/// past (0 and a test failure when refused).
std::uint64_t enable_lockstep(proto::Client& cl) {
  auto ls = cl.request("lockstep", {{"enable", true}});
  EXPECT_TRUE(ls) << ls.error().code << ": " << ls.error().message;
  return ls ? (*ls)["tick"].get<std::uint64_t>() : 0;
}

// Bug 1: alice holds the lease in teleop; bob takes it over and drives;
// alice's client then exits. Bob must keep the lease and teleop.
TEST(IoContract, TheOldHolderLeavingDoesNotEndATakenOverLease) {
  RunningDaemon d(testing::fake_config());
  auto alice = d.connect(proto::Role::control, "alice");
  ASSERT_TRUE(alice) << alice.error().message;
  ASSERT_TRUE((*alice)->set_mode("teleop"));
  auto bob = d.connect(proto::Role::control, "bob", {}, /*takeover=*/true);
  ASSERT_TRUE(bob) << bob.error().message;
  EXPECT_TRUE((*bob)->welcome().lease);
  ASSERT_TRUE((*alice)->wait_event("lease_lost", 2s));
  ASSERT_TRUE((*bob)->set_mode("teleop"));
  ASSERT_TRUE((*bob)->request("drive", {{"seq", 1}, {"left", 0.0}, {"right", 0.0}}));
  (*alice)->close();
  auto watcher = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(watcher);
  // Alice's disconnect has been handled once the server counts one client
  // fewer than bob + the watcher + alice.
  ASSERT_TRUE(obms_test::eventually([&] {
    auto st = (*watcher)->request("status");
    return st && (*st)["clients"]["control"].get<int>() + (*st)["clients"]["monitor"].get<int>() == 2;
  }));
  auto st = (*bob)->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["mode"], "teleop");
  ASSERT_TRUE((*st)["operator"].is_object());
  EXPECT_EQ((*st)["operator"]["name"], "bob");
  auto drive = (*bob)->request("drive", {{"seq", 2}, {"left", 1.0}, {"right", 1.0}});
  EXPECT_TRUE(drive) << drive.error().code << ": " << drive.error().message;
}

// Bug 2: under lock-step, `set_mode teleop` and `drive` sent back to back
// before `step`: the drive is judged after the set_mode, in the order sent.
TEST(IoContract, ADriveAfterSetModeInOneBatchIsJudgedInOrder) {
  RunningDaemon d(testing::sim_lockstep_config(3));
  auto c = d.connect(proto::Role::control, "batch");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  std::uint64_t tick = enable_lockstep(cl);
  ASSERT_NE(tick, 0u);
  for (int round = 0; round < 20; ++round) {
    // One write: set_mode, a neutral drive (the neutral-first rule), a
    // drive, step, nothing waited for in between.
    const std::string batch =
        Json{{"type", "set_mode"}, {"mode", "teleop"}}.dump() + "\n" +
        Json{{"type", "drive"}, {"seq", 1 + 2 * round}, {"left", 0.0}, {"right", 0.0}}.dump() + "\n" +
        Json{{"type", "drive"}, {"seq", 2 + 2 * round}, {"left", 1.0}, {"right", 1.0}}.dump() + "\n" +
        Json{{"type", "step"}, {"tick", tick}}.dump();
    ASSERT_TRUE(cl.send_raw(batch));
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "round " << round;
    tick = t->tick;
    ASSERT_TRUE(t->operator_cmd_rad_s) << "round " << round << ": the drive did not reach tick " << tick;
    EXPECT_DOUBLE_EQ((*t->operator_cmd_rad_s)[0], 1.0);
    while (auto e = cl.next_event(0ms)) EXPECT_NE(e->name, "error") << "round " << round << ": " << e->body.dump();
    // Back to idle for the next round (answered before the step goes).
    ASSERT_TRUE(cl.set_mode("idle"));
  }
}

// Bug 3: a `sim_place` sent right after a reply takes effect at the very
// next tick, every time (the step never overtakes the requests before it).
TEST(IoContract, ARequestBeforeTheStepAlwaysAppliesToTheNextTick) {
  RunningDaemon d(testing::sim_lockstep_config(5));
  auto c = d.connect(proto::Role::control, "placer");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  std::uint64_t tick = enable_lockstep(cl);
  ASSERT_NE(tick, 0u);
  for (int round = 0; round < 60; ++round) {
    ASSERT_TRUE(cl.request("model_info"));
    const double x = 0.6 + 0.01 * (round % 10);
    ASSERT_TRUE(cl.send("sim_place", {{"x", x}, {"y", 0.6}, {"heading_deg", 90.0}}));
    ASSERT_TRUE(cl.step(tick));
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t);
    tick = t->tick;
    ASSERT_TRUE(t->truth);
    EXPECT_NEAR(t->truth->x_m, x, 1e-9) << "round " << round << ": sim_place applied late";
  }
}

// Bug 4: while the loop waits for a step, [loop] requests are answered at
// once: a client may wait for model_info's reply before stepping.
TEST(IoContract, LoopRequestsAreAnsweredWhileTheLoopWaitsForAStep) {
  RunningDaemon d(testing::sim_lockstep_config(7));
  auto c = d.connect(proto::Role::control, "thinker");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  const std::uint64_t tick = enable_lockstep(cl);
  ASSERT_NE(tick, 0u);
  for (int i = 0; i < 5; ++i) {
    auto info = cl.request("model_info", Json::object(), 2000ms);
    ASSERT_TRUE(info) << info.error().code;
    ASSERT_TRUE(cl.request("set_learning", {{"on", i % 2 == 0}}, 2000ms));
  }
  auto st = cl.request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["tick"].get<std::uint64_t>(), tick);  // and still no tick ran
}

int raw_connect(std::uint16_t port, const char* source = nullptr, const char* target = "127.0.0.1") {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  if (source != nullptr) {
    sockaddr_in local{};
    local.sin_family = AF_INET;
    ::inet_pton(AF_INET, source, &local.sin_addr);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&local), sizeof local) != 0) {
      ::close(fd);
      return -1;
    }
  }
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  ::inet_pton(AF_INET, target, &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Issue 27: connections that never say hello fill every slot; an operator
// connecting from another address is still welcomed, and the flood's
// connections are the ones closed.
TEST(IoContract, AFloodOfSilentConnectionsDoesNotLockTheOperatorOut) {
  Config config = testing::fake_config();
  config.server.max_clients = 40;
  config.server.max_unauthenticated = 20;
  config.server.max_unauthenticated_per_address = 20;
  RunningDaemon d(config);
  std::vector<int> flood;
  for (int i = 0; i < 100; ++i) {
    const int fd = raw_connect(d.port(), "127.0.0.2");
    ASSERT_GE(fd, 0) << "connect " << i;
    flood.push_back(fd);
  }
  auto op = d.connect(proto::Role::control, "operator");
  ASSERT_TRUE(op) << op.error().code << ": " << op.error().message;
  auto st = (*op)->request("status");
  ASSERT_TRUE(st);
  EXPECT_LE((*st)["clients"]["unauthenticated"].get<int>(), 20);
  EXPECT_GE((*st)["clients"]["evicted"].get<int>(), 80);
  for (const int fd : flood) ::close(fd);
}

// Issue 27: one address cannot hold more than its share of unfinished
// handshakes; its newest connections push out its own oldest.
TEST(IoContract, OneAddressKeepsAtMostItsShareOfUnfinishedHandshakes) {
  Config config = testing::fake_config();
  config.server.max_unauthenticated = 30;
  config.server.max_unauthenticated_per_address = 5;
  RunningDaemon d(config);
  std::vector<int> flood;
  for (int i = 0; i < 12; ++i) flood.push_back(raw_connect(d.port(), "127.0.0.3"));
  auto m = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(m);
  ASSERT_TRUE(obms_test::eventually([&] {
    auto st = (*m)->request("status");
    return st && (*st)["clients"]["unauthenticated"].get<int>() == 5 && (*st)["clients"]["evicted"].get<int>() == 7;
  }));
  for (const int fd : flood) ::close(fd);
}

// Issue 27: a monitor token without a control token must not open the
// control port to the network.
TEST(ListenVerdict, ControlBeyondLoopbackNeedsAControlToken) {
  struct Case {
    const char* host;
    bool control_token;
    bool monitor_token;
    ListenVerdict expected;
  };
  const Case cases[] = {
      {"127.0.0.1", false, false, ListenVerdict::serve},
      {"127.0.0.1", false, true, ListenVerdict::serve},
      {"127.0.0.1", true, false, ListenVerdict::serve},
      {"127.0.0.1", true, true, ListenVerdict::serve},
      {"localhost", false, true, ListenVerdict::serve},
      {"::1", false, true, ListenVerdict::serve},
      {"0.0.0.0", false, false, ListenVerdict::loopback_fallback},
      {"0.0.0.0", false, true, ListenVerdict::refuse},
      {"0.0.0.0", true, false, ListenVerdict::serve},
      {"0.0.0.0", true, true, ListenVerdict::serve},
      {"192.168.1.20", false, false, ListenVerdict::loopback_fallback},
      {"192.168.1.20", false, true, ListenVerdict::refuse},
      {"192.168.1.20", true, false, ListenVerdict::serve},
      {"::", false, true, ListenVerdict::refuse},
  };
  for (const auto& c : cases) {
    Config config;
    config.server.listen_host = c.host;
    if (c.control_token) config.auth.control_token = "c-secret";
    if (c.monitor_token) config.auth.monitor_token = "m-secret";
    EXPECT_EQ(listen_verdict(config), c.expected)
        << c.host << " control_token=" << c.control_token << " monitor_token=" << c.monitor_token;
  }
}

TEST(ListenVerdict, TheDaemonRefusesToStartWithOnlyAMonitorToken) {
  Config config = testing::fake_config();
  config.server.listen_host = "0.0.0.0";
  config.auth.monitor_token = "m-secret";
  auto backend = make_backend(config);
  ASSERT_TRUE(backend);
  Daemon daemon(config, std::move(*backend), nullptr, ModeRegistry::with_builtins());
  auto r = daemon.start();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_config");
  EXPECT_NE(r.error().message.find("control_token"), std::string::npos) << r.error().message;
}

TEST(ListenVerdict, NoTokenAtAllFallsBackToLoopback) {
  Config config = testing::fake_config();
  config.server.listen_host = "0.0.0.0";
  RunningDaemon d(config);
  // Served on 127.0.0.1 ...
  auto c = d.connect(proto::Role::control, "local");
  EXPECT_TRUE(c);
  // ... and not on another local address.
  const int fd = raw_connect(d.port(), nullptr, "127.0.0.2");
  EXPECT_LT(fd, 0);
  if (fd >= 0) ::close(fd);
}


// Review of issue 26: a drive sent after `step` is for the tick after the
// one the step released (PROTOCOL.md section 10), every time.
TEST(IoContract, ADriveAfterTheStepTakesEffectOneTickLater) {
  RunningDaemon d(testing::sim_lockstep_config(11));
  auto c = d.connect(proto::Role::control, "stepper");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;
  ASSERT_TRUE(cl.set_mode("teleop"));
  std::uint64_t tick = enable_lockstep(cl);
  ASSERT_NE(tick, 0u);
  std::uint64_t seq = 1;
  ASSERT_TRUE(cl.send("drive", {{"seq", seq++}, {"left", 0.0}, {"right", 0.0}}));
  double wanted = 0.0;
  for (int round = 0; round < 30; ++round) {
    const double next = round % 2 == 0 ? 1.0 : 0.5;
    // step first, then the drive: the drive must not reach tick + 1.
    const std::string batch = Json{{"type", "step"}, {"tick", tick}}.dump() + "\n" +
                              Json{{"type", "drive"}, {"seq", seq++}, {"left", next}, {"right", next}}.dump();
    ASSERT_TRUE(cl.send_raw(batch));
    auto t = cl.telemetry_after(tick, 5s);
    ASSERT_TRUE(t) << "round " << round;
    tick = t->tick;
    ASSERT_TRUE(t->operator_cmd_rad_s) << "round " << round;
    EXPECT_DOUBLE_EQ((*t->operator_cmd_rad_s)[0], wanted) << "round " << round << ": a drive sent after the step ran early";
    wanted = next;
  }
}

/// A line-level client: what the server sends, in the order it sends it.
class RawLines {
 public:
  explicit RawLines(std::uint16_t port) : fd_(raw_connect(port)) {}
  ~RawLines() {
    if (fd_ >= 0) ::close(fd_);
  }
  RawLines(const RawLines&) = delete;
  RawLines& operator=(const RawLines&) = delete;
  bool send(const std::string& text) {
    const std::string line = text + "\n";
    return fd_ >= 0 && ::write(fd_, line.data(), line.size()) == static_cast<ssize_t>(line.size());
  }
  /// The next line that is not telemetry or an event.
  std::optional<Json> next_answer() {
    for (;;) {
      auto line = next_line();
      if (!line) return std::nullopt;
      Json j = Json::parse(*line, nullptr, false);
      if (j.is_object() && j.value("type", "") != "telemetry" && j.value("type", "") != "event") return j;
    }
  }

 private:
  std::optional<std::string> next_line() {
    for (;;) {
      const auto nl = buffer_.find('\n');
      if (nl != std::string::npos) {
        std::string line = buffer_.substr(0, nl);
        buffer_.erase(0, nl + 1);
        return line;
      }
      char chunk[4096];
      timeval tv{5, 0};
      ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
      const ssize_t n = ::read(fd_, chunk, sizeof chunk);
      if (n <= 0) return std::nullopt;
      buffer_.append(chunk, static_cast<std::size_t>(n));
    }
  }
  int fd_;
  std::string buffer_;
};

// Review of issue 26: a refusal the io thread could send at once still
// comes after the replies to the requests before it (PROTOCOL.md section 2).
TEST(IoContract, ARefusalDoesNotOvertakeEarlierReplies) {
  RunningDaemon d(testing::fake_config());
  RawLines raw(d.port());
  ASSERT_TRUE(raw.send(Json{{"type", "hello"}, {"version", 1}, {"role", "control"}, {"name", "raw"}}.dump()));
  auto welcome = raw.next_answer();
  ASSERT_TRUE(welcome);
  ASSERT_EQ((*welcome)["type"], "welcome") << welcome->dump();
  for (int round = 0; round < 20; ++round) {
    const int first = 100 + 3 * round;
    ASSERT_TRUE(raw.send(Json{{"type", "set_learning"}, {"id", first}, {"on", round % 2 == 0}}.dump() + "\n" +
                         Json{{"type", "set_mode"}, {"id", first + 1}, {"mode", 5}}.dump() + "\n" +
                         Json{{"type", "fly"}, {"id", first + 2}}.dump()));
    for (int k = 0; k < 3; ++k) {
      auto a = raw.next_answer();
      ASSERT_TRUE(a) << "round " << round;
      EXPECT_EQ((*a)["id"], first + k) << "round " << round << ": " << a->dump();
    }
  }
}

}  // namespace
}  // namespace obms
