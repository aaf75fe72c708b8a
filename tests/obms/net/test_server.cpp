// The communication level through the real TCP server on loopback.
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include "common/version.hpp"
#include "proto/auth.hpp"
#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

// A raw socket, for what the client library would never send.
class RawSocket {
 public:
  explicit RawSocket(std::uint16_t port, int rcvbuf = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    timeval tv{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawSocket() { ::close(fd_); }
  bool ok() const { return ok_; }
  void send(const std::string& s) { ASSERT_EQ(::send(fd_, s.data(), s.size(), MSG_NOSIGNAL), static_cast<ssize_t>(s.size())); }
  /// Next line, or "" on EOF/timeout.
  std::string line() {
    for (;;) {
      if (auto l = buf_.next_line()) return *l;
      char b[4096];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) return "";
      buf_.feed(std::string_view(b, static_cast<std::size_t>(n)));
    }
  }
  proto::Json json() {
    const auto l = line();
    return l.empty() ? proto::Json() : proto::Json::parse(l);
  }
  /// True when the socket has reached EOF right now (non-blocking check).
  bool closed_within_poll() {
    char b;
    return ::recv(fd_, &b, 1, MSG_PEEK | MSG_DONTWAIT) == 0;
  }
  /// True when the server closed the connection.
  bool closed() {
    char b[256];
    for (;;) {
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n == 0) return true;
      if (n < 0) return false;
    }
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
  proto::LineBuffer buf_{1 << 20};
};

TEST(Server, SixtyFourClientsHandshakeAndGetTelemetry) {
  RunningDaemon d(testing::fake_config());
  std::vector<std::unique_ptr<proto::Client>> clients;
  for (int i = 0; i < 64; ++i) {
    auto c = d.connect(proto::Role::monitor, "m" + std::to_string(i));
    ASSERT_TRUE(c) << i << ": " << c.error().message;
    EXPECT_EQ((*c)->welcome().role, proto::Role::monitor);
    EXPECT_FALSE((*c)->welcome().lease);
    ASSERT_TRUE((*c)->subscribe(20.0));
    clients.push_back(std::move(*c));
  }
  for (auto& c : clients) {
    auto t = c->next_telemetry(5s);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->mode, "idle");
    EXPECT_EQ(t->sonar_m.size(), 7u);
  }
  auto st = clients.front()->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["clients"]["monitor"], 64);
}

// Issue 31: welcome and status name the build (PROTOCOL.md sections 3 and 7),
// not a literal, so a client can tell which build it talks to.
TEST(Server, WelcomeAndStatusNameTheBuildsVersion) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(c) << c.error().message;
  const std::string expected = "obms/" + common::full_version();
  EXPECT_EQ((*c)->welcome().server, expected);
  auto st = (*c)->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["server"], expected);
  // From a checkout the commit is part of it: obms/0.1.0+g<12 hex digits>.
  if (!common::git_commit().empty()) {
    EXPECT_EQ(expected.rfind("obms/" + std::string(common::version()) + "+g" + std::string(common::git_commit()), 0), 0u);
  }
}

TEST(Server, TokensAreCheckedByChallengeResponse) {
  auto cfg = testing::fake_config();
  cfg.auth.control_token = "secret-control";
  cfg.auth.monitor_token = "secret-monitor";
  RunningDaemon d(cfg);
  auto good = d.connect(proto::Role::monitor, "m", "secret-monitor");
  ASSERT_TRUE(good) << good.error().message;
  auto wrong = d.connect(proto::Role::control, "c", "secret-monitor");  // the other role's token
  ASSERT_FALSE(wrong);
  EXPECT_EQ(wrong.error().code, "auth_failed");
  auto none = d.connect(proto::Role::control, "c");
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, "auth_failed");
  // The token never crosses the wire: the server sends only a nonce.
  RawSocket raw(d.port());
  raw.send("{\"type\":\"hello\",\"version\":1,\"role\":\"control\",\"name\":\"raw\"}\n");
  const auto ch = raw.json();
  ASSERT_EQ(ch["type"], "challenge");
  const std::string nonce = ch["nonce"];
  EXPECT_EQ(nonce.size(), 64u);
  raw.send("{\"type\":\"auth\",\"hmac\":\"" + proto::auth_response("secret-control", proto::Role::control, nonce) + "\"}\n");
  const auto w = raw.json();
  EXPECT_EQ(w["type"], "welcome");
  EXPECT_EQ(w["lease"], true);
}

TEST(Server, SecondOperatorRefusedUnlessItTakesOver) {
  RunningDaemon d(testing::fake_config());
  auto first = d.connect(proto::Role::control, "alice");
  ASSERT_TRUE(first);
  EXPECT_TRUE((*first)->welcome().lease);
  auto second = d.connect(proto::Role::control, "bob");
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, "lease_held");
  EXPECT_NE(second.error().message.find("alice"), std::string::npos);
  auto third = d.connect(proto::Role::control, "carol", {}, /*takeover=*/true);
  ASSERT_TRUE(third) << third.error().message;
  EXPECT_TRUE((*third)->welcome().lease);
  auto lost = (*first)->wait_event("lease_lost", 5s);
  ASSERT_TRUE(lost);
  EXPECT_EQ(lost->body["reason"], "taken_over");
  EXPECT_EQ(lost->body["by"]["name"], "carol");
  // The old holder is a monitor now.
  EXPECT_EQ((*first)->set_mode("teleop").error().code, "forbidden");
  EXPECT_TRUE((*third)->set_mode("teleop"));
}

TEST(Server, TakeoverCanBeDisabled) {
  auto cfg = testing::fake_config();
  cfg.server.allow_takeover = false;
  RunningDaemon d(cfg);
  auto first = d.connect(proto::Role::control, "alice");
  ASSERT_TRUE(first);
  auto second = d.connect(proto::Role::control, "bob", {}, true);
  ASSERT_FALSE(second);
  EXPECT_EQ(second.error().code, "lease_held");
}

TEST(Server, MonitorsAreReadOnly) {
  RunningDaemon d(testing::fake_config());
  auto m = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(m);
  EXPECT_EQ((*m)->set_mode("teleop").error().code, "forbidden");
  EXPECT_EQ((*m)->request("drive", {{"seq", 1}, {"left", 0}, {"right", 0}}).error().code, "forbidden");
  EXPECT_TRUE((*m)->request("model_info"));
  EXPECT_TRUE((*m)->ping());
}

TEST(Server, MalformedMessagesGetDocumentedErrorsAndTheConnectionSurvives) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::control, "c");
  ASSERT_TRUE(c);
  auto& cl = **c;
  struct Case {
    std::string line;
    std::string code;
  };
  const std::vector<Case> cases = {
      {"this is not json", "bad_json"},
      {"[1,2,3]", "bad_message"},
      {"{\"id\":3}", "bad_message"},
      {"{\"type\":42}", "bad_message"},
      {"{\"type\":\"teleport\",\"id\":1}", "unknown_type"},
      {"{\"type\":\"set_mode\",\"id\":2}", "missing_field"},
      {"{\"type\":\"set_mode\",\"id\":3,\"mode\":7}", "bad_field"},
      {"{\"type\":\"subscribe\",\"id\":4,\"rate_hz\":1e300}", "bad_field"},
      {"{\"type\":\"subscribe\",\"id\":5,\"rate_hz\":NaN}", "bad_json"},
      {"{\"type\":\"subscribe\",\"id\":6,\"rate_hz\":1e999}", "bad_json"},
      {"{\"type\":\"ping\",\"id\":-4}", "bad_field"},
      {"{\"type\":\"hello\",\"id\":8,\"version\":1,\"role\":\"control\",\"name\":\"x\"}", "bad_message"},
  };
  for (const auto& k : cases) {
    ASSERT_TRUE(cl.send_raw(k.line));
    auto e = cl.wait_event("error", 5s);
    if (!e) {
      // Errors with an id are delivered as replies; ask with the same id.
      ADD_FAILURE() << "no error for " << k.line;
      continue;
    }
    EXPECT_EQ(e->body["error"]["code"], k.code) << k.line;
    EXPECT_FALSE(e->body["error"]["message"].get<std::string>().empty());
  }
  EXPECT_TRUE(cl.ping()) << "the connection must survive malformed messages";
  ASSERT_TRUE(cl.set_mode("teleop"));
  EXPECT_EQ(cl.request("drive", {{"seq", 1}, {"left", "fast"}, {"right", 0}}).error().code, "bad_field");
  EXPECT_EQ(cl.request("drive", {{"left", 0}, {"right", 0}}).error().code, "missing_field");
  EXPECT_EQ(cl.request("drive", {{"seq", 1}, {"left", 1e9}, {"right", 0}}).error().code, "bad_field");
  EXPECT_TRUE(cl.request("drive", {{"seq", 10}, {"left", 0}, {"right", 0}}));
  EXPECT_EQ(cl.request("drive", {{"seq", 9}, {"left", 0}, {"right", 0}}).error().code, "stale_command");
  EXPECT_TRUE(cl.ping());
}

TEST(Server, OversizeLineDropsOnlyThatClient) {
  auto cfg = testing::fake_config();
  cfg.server.max_line_bytes = 4096;
  RunningDaemon d(cfg);
  auto other = d.connect(proto::Role::monitor, "bystander");
  ASSERT_TRUE(other);
  RawSocket raw(d.port());
  raw.send("{\"type\":\"hello\",\"version\":1,\"role\":\"monitor\",\"name\":\"big\"}\n");
  ASSERT_EQ(raw.json()["type"], "welcome");
  raw.send("{\"type\":\"ping\",\"pad\":\"" + std::string(5000, 'x') + "\"}\n");
  proto::Json e;
  do {
    e = raw.json();
  } while (!e.is_null() && e["type"] != "error");
  EXPECT_EQ(e["error"]["code"], "line_too_long");
  EXPECT_TRUE(raw.closed());
  EXPECT_TRUE((*other)->ping());
}

TEST(Server, RequestBeforeHelloIsNotReadyAndBadVersionCloses) {
  RunningDaemon d(testing::fake_config());
  RawSocket raw(d.port());
  raw.send("{\"type\":\"ping\",\"id\":1}\n");
  const auto e = raw.json();
  EXPECT_EQ(e["error"]["code"], "not_ready");
  EXPECT_EQ(e["id"], 1);
  raw.send("{\"type\":\"hello\",\"version\":2,\"role\":\"monitor\",\"name\":\"x\"}\n");
  EXPECT_EQ(raw.json()["error"]["code"], "bad_version");
  EXPECT_TRUE(raw.closed());
}

TEST(Server, StalledMonitorLosesOldestTelemetryAndDoesNotDelayOthers) {
  auto cfg = testing::fake_config();
  cfg.control.rate_hz = 200.0;
  cfg.server.send_queue_telemetry = 4;
  RunningDaemon d(cfg);
  // A monitor that never reads: subscribe raw, then stop reading.
  RawSocket stalled(d.port(), 4096);
  stalled.send("{\"type\":\"hello\",\"version\":1,\"role\":\"monitor\",\"name\":\"stalled\"}\n");
  ASSERT_EQ(stalled.json()["type"], "welcome");
  // Big enough telemetry backlog to fill the kernel buffers: 200 Hz.
  stalled.send("{\"type\":\"subscribe\",\"rate_hz\":200}\n");
  auto healthy = d.connect(proto::Role::monitor, "healthy");
  ASSERT_TRUE(healthy);
  ASSERT_TRUE((*healthy)->subscribe(200.0));
  // The healthy monitor keeps receiving (ticks may coalesce under load, so
  // only progress is asserted, not every tick).
  std::uint64_t last = 0;
  int received = 0;
  while (received < 1000) {
    auto t = (*healthy)->next_telemetry(5s);
    ASSERT_TRUE(t) << "healthy monitor starved after " << received;
    EXPECT_GT(t->tick, last);
    last = t->tick;
    ++received;
  }
  EXPECT_TRUE((*healthy)->ping());
  // The stalled client is still connected; it only costs its own queue.
  EXPECT_FALSE(stalled.closed_within_poll());
}

TEST(Server, TelemetryComesAtTheRequestedRateInControlTime) {
  // Lock-step, so every tick is seen by the io thread: the rate is a matter
  // of control time only, whatever the machine's load.
  auto cfg = testing::sim_lockstep_config(5);
  cfg.control.rate_hz = 100.0;
  RunningDaemon d(cfg);
  auto m = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(m);
  EXPECT_DOUBLE_EQ(*(*m)->subscribe(25.0), 25.0);
  auto c = d.connect(proto::Role::control, "stepper");
  ASSERT_TRUE(c);
  auto ls = (*c)->request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();
  for (int i = 0; i < 48; ++i) {
    ASSERT_TRUE((*c)->step(tick));
    auto t = (*c)->telemetry_after(tick, 5s);
    ASSERT_TRUE(t);
    tick = t->tick;
  }
  auto first = (*m)->next_telemetry(5s);
  ASSERT_TRUE(first);
  std::uint64_t prev = first->tick;
  for (int i = 0; i < 10; ++i) {
    auto t = (*m)->next_telemetry(5s);
    ASSERT_TRUE(t);
    EXPECT_EQ(t->tick - prev, 4u);  // 100 Hz loop, 25 Hz asked: every 4th tick
    prev = t->tick;
  }
  EXPECT_DOUBLE_EQ(*(*m)->subscribe(500.0), 100.0);  // capped at the loop rate
}

TEST(Server, OperatorDisconnectZeroesWheelsAndTellsMonitors) {
  RunningDaemon d(testing::fake_config());
  auto m = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(m);
  ASSERT_TRUE((*m)->subscribe(20.0));
  {
    auto c = d.connect(proto::Role::control, "driver");
    ASSERT_TRUE(c);
    ASSERT_TRUE((*c)->set_mode("teleop"));
    ASSERT_TRUE((*c)->drive(0, 0));
    for (int i = 0; i < 6; ++i) {
      ASSERT_TRUE((*c)->drive(2.0, 2.0));
      std::this_thread::sleep_for(20ms);
    }
    // Wait until the monitor sees the robot driven.
    bool moving = false;
    for (int i = 0; i < 100 && !moving; ++i) {
      auto t = (*m)->next_telemetry(2s);
      ASSERT_TRUE(t);
      moving = t->wheel_cmd_rad_s[0] > 0.0;
    }
    ASSERT_TRUE(moving);
  }  // the operator disconnects
  auto ev = (*m)->wait_event("mode", 5s);
  while (ev && ev->body["mode"] != "idle") ev = (*m)->wait_event("mode", 5s);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->body["mode"], "idle");
  EXPECT_EQ(ev->body["reason"], "operator_lost");
  (*m)->clear_telemetry();
  auto t = (*m)->next_telemetry(5s);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->wheel_cmd_rad_s[0], 0.0);
  EXPECT_FALSE(t->operator_info);
}

}  // namespace
}  // namespace obms
