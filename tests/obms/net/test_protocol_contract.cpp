// What PROTOCOL.md promises, checked over real TCP against an in-process
// daemon (issue 15): sequence numbers per lease, refused drive commands said
// so, back-pressure on pipelined requests, and the points where the spec and
// the daemon used to disagree. Lock-step (simulated clock) wherever time
// matters, so nothing here depends on the machine's speed.

#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <set>
#include <string>
#include <thread>

#include "obms/realtime.hpp"
#include "tests/obms/daemon_fixture.hpp"
#include "tests/obms_store/fixture.hpp"
#include "tests/support/eventually.hpp"
#include "tests/support/temp_dir.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

// Steps the lock-step loop once (after `tick`) and returns the telemetry of
// the next tick.
proto::Telemetry step_once(proto::Client& c, std::uint64_t& tick) {
  EXPECT_TRUE(c.step(tick));
  auto t = c.telemetry_after(tick, 5s);
  EXPECT_TRUE(t) << "no telemetry after tick " << tick;
  if (!t) return {};
  tick = t->tick;
  return *t;
}

// A client that speaks the protocol by hand: it can pipeline, and stop reading.
class RawClient {
 public:
  explicit RawClient(std::uint16_t port, int rcvbuf_bytes = 0) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    // Before connect, so the advertised window is small from the start.
    if (rcvbuf_bytes > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~RawClient() { ::close(fd_); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;

  [[nodiscard]] bool ok() const { return ok_; }
  /// Writes all of `bytes` (blocking).
  bool write_all(const std::string& bytes) {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n <= 0) return false;
      done += static_cast<std::size_t>(n);
    }
    return true;
  }
  /// Next line, waiting up to timeout; "" on timeout, EOF or error
  /// (eof() / reset() tell which).
  std::string line(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto l = buf_.next_line()) return *l;
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
      if (left <= 0 || eof_ || reset_) return "";
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      char b[8192];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n == 0) eof_ = true;
      if (n < 0) reset_ = true;
      if (n <= 0) return "";
      buf_.feed(std::string_view(b, static_cast<std::size_t>(n)));
    }
  }
  proto::Json json(std::chrono::milliseconds timeout) {
    const auto l = line(timeout);
    return l.empty() ? proto::Json() : proto::Json::parse(l);
  }
  [[nodiscard]] bool eof() const { return eof_; }
  [[nodiscard]] bool reset() const { return reset_; }

 private:
  int fd_ = -1;
  bool ok_ = false;
  bool eof_ = false;
  bool reset_ = false;
  proto::LineBuffer buf_{1 << 20};
};

// Enables lock-step for `c`; returns the current tick.
std::uint64_t start_lockstep(proto::Client& c) {
  auto ls = c.request("lockstep", {{"enable", true}});
  EXPECT_TRUE(ls) << ls.error().message;
  return ls ? (*ls)["tick"].get<std::uint64_t>() : 0;
}

// Issue 15, bug 3: after a takeover the new holder's seq numbers start
// again; its commands were acknowledged but never applied while their seq was
// at or below the previous holder's last one.
TEST(ProtocolContract, NewOperatorDrivesWithItsOwnSeqAfterTakeover) {
  RunningDaemon d(testing::sim_lockstep_config(3));
  auto a = d.connect(proto::Role::control, "alice");
  ASSERT_TRUE(a) << a.error().message;
  ASSERT_TRUE((*a)->set_mode("teleop"));
  std::uint64_t tick = start_lockstep(**a);
  for (std::uint64_t seq = 1; seq <= 100; ++seq) {
    const double v = seq == 1 ? 0.0 : 1.0;
    auto r = (*a)->request("drive", {{"seq", seq}, {"left", v}, {"right", v}});
    ASSERT_TRUE(r) << "seq " << seq << ": " << r.error().message;
    const auto t = step_once(**a, tick);
    if (seq == 100) {
      EXPECT_EQ(t.seq, 100u);
      EXPECT_GT(t.wheel_cmd_rad_s[0], 0.0) << "alice drives";
    }
  }

  auto b = d.connect(proto::Role::control, "bob", {}, /*takeover=*/true);
  ASSERT_TRUE(b) << b.error().message;
  ASSERT_TRUE((*a)->wait_event("lease_lost", 5s));
  // Alice's teleop ended with her lease; bob enters it again before any tick.
  ASSERT_TRUE((*b)->set_mode("teleop"));
  tick = start_lockstep(**b);
  auto neutral = (*b)->request("drive", {{"seq", 1}, {"left", 0.0}, {"right", 0.0}});
  ASSERT_TRUE(neutral) << neutral.error().message;
  EXPECT_EQ((*neutral)["seq"], 1);
  auto t = step_once(**b, tick);
  EXPECT_FALSE(t.neutral_required) << "bob's neutral seq 1 must clear the latch";
  const auto start = t.truth;
  ASSERT_TRUE(start);
  for (std::uint64_t seq = 2; seq <= 21; ++seq) {
    auto r = (*b)->request("drive", {{"seq", seq}, {"left", 2.0}, {"right", 2.0}});
    ASSERT_TRUE(r) << "seq " << seq << ": " << r.error().message;
    t = step_once(**b, tick);
    EXPECT_EQ(t.seq, seq) << "bob's command is the one applied";
  }
  EXPECT_FALSE(t.neutral_required);
  EXPECT_GT(t.wheel_cmd_rad_s[0], 1.0);
  ASSERT_TRUE(t.truth);
  EXPECT_GT(std::hypot(t.truth->x_m - start->x_m, t.truth->y_m - start->y_m), 0.05) << "the robot moved";
}

// Issue 15, bug 3: a command that is not applied is not acknowledged. While
// the neutral latch is set a non-neutral drive is refused with
// neutral_required, and no operator command is in force (operator_cmd_rad_s
// null).
TEST(ProtocolContract, DriveWhileNeutralIsRequiredIsRefusedAndNoOperatorCommandIsInForce) {
  RunningDaemon d(testing::sim_lockstep_config(4));
  auto c = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE((*c)->set_mode("teleop"));
  std::uint64_t tick = start_lockstep(**c);
  auto refused = (*c)->request("drive", {{"seq", 1}, {"left", 2.0}, {"right", 2.0}});
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().code, "neutral_required");
  // Without an id the refusal is an error line with id null.
  ASSERT_TRUE((*c)->send("drive", {{"seq", 2}, {"left", 2.0}, {"right", 2.0}}));
  auto e = (*c)->wait_event("error", 5s);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->body["error"]["code"], "neutral_required");
  EXPECT_TRUE(e->body["id"].is_null());
  auto t = step_once(**c, tick);
  EXPECT_TRUE(t.neutral_required);
  EXPECT_FALSE(t.operator_cmd_rad_s) << "no operator command is in force while neutral is required";
  EXPECT_EQ(t.wheel_cmd_rad_s[0], 0.0);
  EXPECT_FALSE(t.seq);
  // A refused command does not use up its seq: 1 is still free.
  auto ok = (*c)->request("drive", {{"seq", 1}, {"left", 0.0}, {"right", 0.0}});
  ASSERT_TRUE(ok) << ok.error().message;
  // Accepted right after the neutral one, before any tick: it will be applied.
  auto go = (*c)->request("drive", {{"seq", 2}, {"left", 2.0}, {"right", 2.0}});
  ASSERT_TRUE(go) << go.error().message;
  t = step_once(**c, tick);
  EXPECT_FALSE(t.neutral_required);
  ASSERT_TRUE(t.operator_cmd_rad_s);
  EXPECT_EQ((*t.operator_cmd_rad_s)[0], 2.0);
  EXPECT_EQ(t.seq, 2u);
}


// Issue 15, bug 5: 1100 requests pipelined in one write used to get 2
// replies and then EOF (the queue's hard bound closed the connection without
// a word). With back-pressure every request gets its one reply.
TEST(ProtocolContract, PipelinedRequestsInOneWriteAllGetTheirReplies) {
  RunningDaemon d(testing::fake_config());
  RawClient c(d.port());
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(c.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"pipeliner"})" "\n"));
  ASSERT_EQ(c.json(5s)["type"], "welcome");
  // Every third one is answered by the control loop ([loop]), the others by
  // the io thread: both kinds count as in flight.
  constexpr int kRequests = 1100;
  std::string batch;
  for (int id = 1; id <= kRequests; ++id) {
    batch += std::string(R"({"type":")") + (id % 3 == 0 ? "model_info" : "ping") + R"(","id":)" + std::to_string(id) +
             "}\n";
  }
  // One write (about 30 KB, far less than the socket buffers hold), then read.
  ASSERT_TRUE(c.write_all(batch));
  std::vector<int> seen(kRequests + 1, 0);
  int replies = 0;
  int last_ping = 0;
  while (replies < kRequests) {
    const auto m = c.json(10s);
    ASSERT_FALSE(m.is_null()) << "after " << replies << " replies: " << (c.eof() ? "EOF" : c.reset() ? "reset" : "timeout");
    if (m["type"] == "event") continue;
    ASSERT_EQ(m["type"], "reply") << m.dump();
    const int id = m["id"].get<int>();
    ASSERT_GE(id, 1);
    ASSERT_LE(id, kRequests);
    EXPECT_EQ(++seen[id], 1) << "reply " << id << " twice";
    if (id % 3 != 0) {
      EXPECT_GT(id, last_ping) << "io replies come in request order";
      last_ping = id;
    }
    ++replies;
  }
  // The connection is still served.
  ASSERT_TRUE(c.write_all(R"({"type":"ping","id":5000})" "\n"));
  auto m = c.json(5s);
  while (!m.is_null() && m["type"] == "event") m = c.json(5s);
  EXPECT_EQ(m["id"], 5000);
}

// Issue 15, bug 5: a client that never reads used to be reset without the
// send_queue_overflow line. Its own requests are no longer read beyond the
// in-flight limit; events push it over the hard bound, and then it gets the
// documented last line and an orderly end of stream, while a monitor is not
// disturbed.
TEST(ProtocolContract, ClientThatNeverReadsGetsOverflowLineThenEndOfStreamAndMonitorsAreUndisturbed) {
  auto cfg = testing::fake_config();
  cfg.server.send_queue_hard_max = 64;
  cfg.server.max_requests_in_flight = 16;
  cfg.server.send_buffer_bytes = 4096;
  RunningDaemon d(cfg);
  auto monitor = d.connect(proto::Role::monitor, "watcher");
  ASSERT_TRUE(monitor);
  ASSERT_TRUE((*monitor)->subscribe(20.0));
  auto op = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(op);

  RawClient stuck(d.port(), 2048);
  ASSERT_TRUE(stuck.ok());
  ASSERT_TRUE(stuck.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"stuck"})" "\n"));
  // Far more status requests (about 1.5 KB of reply each) than its buffers
  // and the in-flight limit hold; it reads nothing from here on.
  std::string batch;
  for (int id = 1; id <= 300; ++id) batch += R"({"type":"status","id":)" + std::to_string(id) + "}\n";
  ASSERT_TRUE(stuck.write_all(batch));
  auto monitors = [&] {
    auto st = (*monitor)->request("status");
    return st ? (*st)["clients"]["monitor"].get<int>() : -1;
  };
  ASSERT_TRUE(obms_test::eventually([&] { return monitors() == 2; }, 10s));
  // Mode events go to every client, the one that does not read included.
  bool gone = false;
  for (int i = 0; i < 2000 && !gone; ++i) {
    ASSERT_TRUE((*op)->set_mode(i % 2 == 0 ? "teleop" : "idle"));
    gone = monitors() == 1;
  }
  ASSERT_TRUE(gone) << "the client that does not read was never dropped";
  // The monitor kept its service throughout.
  (*monitor)->clear_telemetry();
  ASSERT_TRUE((*monitor)->next_telemetry(5s));
  EXPECT_TRUE((*monitor)->ping());

  // Now it reads: what was in transit, then the overflow line, then EOF.
  proto::Json last;
  int lines = 0;
  for (;;) {
    const auto m = stuck.json(5s);
    if (m.is_null()) break;
    last = m;
    ++lines;
  }
  EXPECT_TRUE(stuck.eof()) << "the connection must end with an orderly EOF, not a reset or silence";
  EXPECT_FALSE(stuck.reset());
  ASSERT_FALSE(last.is_null()) << "nothing arrived";
  EXPECT_EQ(last["type"], "error") << last.dump();
  EXPECT_EQ(last["error"]["code"], "send_queue_overflow") << "after " << lines << " lines";
  EXPECT_TRUE(last["id"].is_null());
}

// Issue 15: status.loop is the loop object of PROTOCOL.md section 7, and
// reports the real-time setup in force (none by default).
TEST(ProtocolContract, StatusLoopHasTheDocumentedFields) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(c);
  auto st = (*c)->request("status");
  ASSERT_TRUE(st) << st.error().message;
  const auto& loop = (*st)["loop"];
  ASSERT_TRUE(loop.is_object()) << st->dump();
  std::set<std::string> keys;
  for (const auto& [k, v] : loop.items()) keys.insert(k);
  EXPECT_EQ(keys, (std::set<std::string>{"period_ms", "overruns", "worst_late_ms", "realtime"}));
  EXPECT_DOUBLE_EQ(loop["period_ms"].get<double>(), 1000.0 / Config{}.control.rate_hz);
  EXPECT_TRUE(loop["overruns"].is_number_unsigned()) << loop.dump();
  EXPECT_GE(loop["worst_late_ms"].get<double>(), 0.0);
  EXPECT_EQ(loop["realtime"], proto::Json::parse(R"({"priority":0,"memory_locked":false,"cpus":[],"io_priority":0})"));
}

// cpu_affinity end to end: the control thread is pinned where asked (a CPU
// this process may use), and status says so. A CPU it cannot use stops
// start-up naming the key.
TEST(ProtocolContract, StatusLoopShowsTheControlThreadsAffinity) {
  const int cpu = allowed_cpus().back();
  Config config = testing::fake_config();
  config.control.cpu_affinity = {cpu};
  RunningDaemon d(config);
  auto c = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(c);
  const proto::Json want = proto::Json::array({cpu});
  proto::Json cpus;
  // The thread applies it as it starts, perhaps after the first status.
  EXPECT_TRUE(obms_test::eventually([&] {
    auto st = (*c)->request("status");
    if (st) cpus = (*st)["loop"]["realtime"]["cpus"];
    return cpus == want;
  })) << cpus.dump();

  Config bad = testing::fake_config();
  bad.control.cpu_affinity = {ControlConfig::kMaxCpu};
  try {
    RunningDaemon refused(bad);
    ADD_FAILURE() << "started with cpu_affinity = [" << ControlConfig::kMaxCpu << "]";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("control.cpu_affinity: CPU 1023 is not available to obms"), std::string::npos)
        << e.what();
  }
}

// Issue 33: [control] io_realtime_priority puts the io thread (which reads
// and decodes a drive before it wakes the control thread) under SCHED_FIFO,
// and status says so. Checked in /proc: exactly one thread of this process
// runs SCHED_FIFO at that priority once the daemon serves (the control
// thread stays normal; realtime_priority is 0). Needs the privilege
// (CI runs as root); without it the test is skipped, as obms then only warns.
TEST(ProtocolContract, IoRealtimePriorityPutsTheIoThreadUnderFifo) {
  bool privileged = false;
  std::thread probe([&] {
    sched_param p{};
    p.sched_priority = 1;
    privileged = ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &p) == 0;
  });
  probe.join();
  if (!privileged) GTEST_SKIP() << "this process may not use SCHED_FIFO (no CAP_SYS_NICE / LimitRTPRIO)";

  constexpr int kIoPriority = 3;
  const auto fifo_threads_at = [](int priority) {
    int n = 0;
    for (const auto& task : std::filesystem::directory_iterator("/proc/self/task")) {
      const int tid = std::stoi(task.path().filename().string());
      sched_param p{};
      if (::sched_getparam(tid, &p) == 0 && ::sched_getscheduler(tid) == SCHED_FIFO && p.sched_priority == priority) ++n;
    }
    return n;
  };
  Config config = testing::fake_config();
  config.control.io_realtime_priority = kIoPriority;
  RunningDaemon d(config);
  auto c = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(c);
  // The first request is answered by the io thread, which set its policy
  // before it served anything.
  auto st = (*c)->request("status");
  ASSERT_TRUE(st) << st.error().message;
  EXPECT_EQ((*st)["loop"]["realtime"]["io_priority"], kIoPriority) << st->dump();
  EXPECT_EQ((*st)["loop"]["realtime"]["priority"], 0) << st->dump();
  EXPECT_EQ(fifo_threads_at(kIoPriority), 1);
}

// Issue 15, bug 6 (code fixed): status.model is the whole model object of
// model_info, input_kind included.
TEST(ProtocolContract, StatusModelHasEveryFieldOfTheModelObject) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::monitor, "m");
  ASSERT_TRUE(c);
  auto info = (*c)->request("model_info");
  ASSERT_TRUE(info) << info.error().message;
  auto st = (*c)->request("status");
  ASSERT_TRUE(st);
  const auto& model = (*st)["model"];
  std::set<std::string> info_keys;
  std::set<std::string> status_keys;
  for (const auto& [k, v] : info->items()) info_keys.insert(k);
  for (const auto& [k, v] : model.items()) status_keys.insert(k);
  EXPECT_EQ(status_keys, info_keys);
  EXPECT_EQ(model["input_kind"], (*info)["input_kind"]);
  EXPECT_TRUE(model["input_kind"] == "sonar" || model["input_kind"] == "sonar+compass") << model.dump();
  EXPECT_EQ(model["preset"], (*info)["preset"]);
  EXPECT_EQ(model["mirror"], (*info)["mirror"]);
}

// Issue 15, bug 6 (spec fixed): without a database telemetry has no
// `session` field, and status says `session: null`.
TEST(ProtocolContract, WithoutADatabaseTelemetryHasNoSessionFieldAndStatusSaysNull) {
  RunningDaemon d(testing::fake_config());
  RawClient c(d.port());
  ASSERT_TRUE(c.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"m"})" "\n"));
  ASSERT_EQ(c.json(5s)["type"], "welcome");
  ASSERT_TRUE(c.write_all(R"({"type":"status","id":1})" "\n" R"({"type":"subscribe","rate_hz":20})" "\n"));
  bool status_seen = false;
  bool telemetry_seen = false;
  while (!status_seen || !telemetry_seen) {
    const auto m = c.json(5s);
    ASSERT_FALSE(m.is_null());
    if (m["type"] == "reply" && m["id"] == 1) {
      status_seen = true;
      ASSERT_TRUE(m["result"].contains("session"));
      EXPECT_TRUE(m["result"]["session"].is_null());
      EXPECT_TRUE(m["result"]["store"].is_null());
    } else if (m["type"] == "telemetry") {
      telemetry_seen = true;
      EXPECT_FALSE(m.contains("session")) << m.dump();
    }
  }
}

// ... and with one, telemetry carries it (the open session's id).
TEST(ProtocolContract, WithADatabaseTelemetryCarriesTheSession) {
  obms_test::TempDir dir;
  obms_store_test::RecordingDaemon d(obms_store_test::sim_config(dir));
  auto c = d.connect(proto::Role::control, "op");
  std::uint64_t tick = start_lockstep(*c);
  const auto t = step_once(*c, tick);
  EXPECT_TRUE(t.has_store);
  EXPECT_TRUE(t.session_id) << "auto_session opened one at start-up";
}

// Issue 15, bug 6 (spec made explicit): hello or auth after the handshake is
// bad_message with the request's id, and the connection survives.
TEST(ProtocolContract, AuthAfterTheHandshakeIsBadMessage) {
  RunningDaemon d(testing::fake_config());
  RawClient c(d.port());
  ASSERT_TRUE(c.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"m"})" "\n"));
  ASSERT_EQ(c.json(5s)["type"], "welcome");
  ASSERT_TRUE(c.write_all(R"({"type":"auth","id":7,"hmac":"00"})" "\n"));
  const auto e = c.json(5s);
  EXPECT_EQ(e["error"]["code"], "bad_message") << e.dump();
  EXPECT_EQ(e["id"], 7);
  ASSERT_TRUE(c.write_all(R"({"type":"ping","id":8})" "\n"));
  EXPECT_EQ(c.json(5s)["id"], 8);
}

// Issue 15, bug 6 (code fixed): a whitespace-only line is ignored like an
// empty one, not answered bad_json.
TEST(ProtocolContract, WhitespaceOnlyLinesAreIgnored) {
  RunningDaemon d(testing::fake_config());
  RawClient c(d.port());
  ASSERT_TRUE(c.write_all("  \t \r\n" R"({"type":"hello","version":1,"role":"monitor","name":"m"})" "\n"));
  ASSERT_EQ(c.json(5s)["type"], "welcome");
  ASSERT_TRUE(c.write_all("\n   \n\t\r\n \r\n" R"({"type":"ping","id":1})" "\n"));
  const auto m = c.json(5s);
  EXPECT_EQ(m["type"], "reply") << m.dump();
  EXPECT_EQ(m["id"], 1);
}

// Issue 15, bug 6 (code fixed): an unknown mode's error lists the modes
// set_mode accepts (not estop/fault, which it refuses).
TEST(ProtocolContract, UnknownModeErrorListsTheModesSetModeAccepts) {
  RunningDaemon d(testing::fake_config());
  auto c = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(c);
  auto r = (*c)->set_mode("warp");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_EQ(r.error().message, "set_mode.mode: unknown mode 'warp' (set_mode accepts: idle, teleop, autonomous)");
  // Each one listed is accepted.
  for (const char* mode : {"teleop", "autonomous", "idle"}) {
    auto m = (*c)->set_mode(mode);
    EXPECT_TRUE(m || m.error().code == "no_model") << mode << ": " << m.error().code;
  }
}

// Issue 15, bug 6 (code fixed): a monitor's takeover: true is refused, not
// silently ignored.
TEST(ProtocolContract, MonitorAskingForTakeoverIsRefused) {
  RunningDaemon d(testing::fake_config());
  auto op = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(op);
  auto m = d.connect(proto::Role::monitor, "m", {}, /*takeover=*/true);
  ASSERT_FALSE(m);
  EXPECT_EQ(m.error().code, "bad_field");
  EXPECT_NE(m.error().message.find("hello.takeover"), std::string::npos) << m.error().message;
  // takeover: false is fine for a monitor, and the lease did not move.
  RawClient raw(d.port());
  ASSERT_TRUE(raw.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"m2","takeover":false})" "\n"));
  const auto w = raw.json(5s);
  EXPECT_EQ(w["type"], "welcome");
  EXPECT_EQ(w["lease"], false);
  auto st = (*op)->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["operator"]["name"], "op");
}

// Issue 15, bug 6 (specified): wheel and body velocities together are
// bad_field; each field lies in -1000..1000; half a pair is missing_field.
TEST(ProtocolContract, DriveFieldsAreEitherWheelOrBodyVelocitiesWithinPlusMinus1000) {
  // Lock-step, never stepped: no tick runs, so no deadman can latch between requests.
  RunningDaemon d(testing::sim_lockstep_config(6));
  auto c = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(c);
  ASSERT_TRUE((*c)->set_mode("teleop"));
  auto drive = [&](proto::Json fields) { return (*c)->request("drive", std::move(fields)); };
  auto code = [](const common::Result<proto::Json>& r) { return r ? std::string("ok") : r.error().code; };
  std::uint64_t seq = 1;
  ASSERT_EQ(code(drive({{"seq", seq++}, {"left", 0.0}, {"right", 0.0}})), "ok");  // neutral first
  EXPECT_EQ(code(drive({{"seq", seq}, {"left", 1.0}, {"right", 1.0}, {"linear_m_s", 0.1}, {"angular_rad_s", 0.0}})),
            "bad_field");
  EXPECT_EQ(code(drive({{"seq", seq}, {"left", 1.0}, {"angular_rad_s", 0.0}})), "bad_field");
  EXPECT_EQ(code(drive({{"seq", seq}})), "missing_field");
  auto half = drive({{"seq", seq}, {"angular_rad_s", 0.5}});
  ASSERT_FALSE(half);
  EXPECT_EQ(half.error().code, "missing_field");
  EXPECT_NE(half.error().message.find("drive.linear_m_s"), std::string::npos) << half.error().message;
  EXPECT_EQ(code(drive({{"seq", seq}, {"left", 1000.5}, {"right", 0.0}})), "bad_field");
  EXPECT_EQ(code(drive({{"seq", seq}, {"left", 0.0}, {"right", -1001.0}})), "bad_field");
  EXPECT_EQ(code(drive({{"seq", seq}, {"linear_m_s", 1000.01}, {"angular_rad_s", 0.0}})), "bad_field");
  EXPECT_EQ(code(drive({{"seq", seq}, {"linear_m_s", 0.0}, {"angular_rad_s", -1000.01}})), "bad_field");
  // The bounds themselves are accepted (the limits clip them).
  EXPECT_EQ(code(drive({{"seq", seq++}, {"left", 1000.0}, {"right", -1000.0}})), "ok");
  EXPECT_EQ(code(drive({{"seq", seq++}, {"linear_m_s", -1000.0}, {"angular_rad_s", 1000.0}})), "ok");
}

// Issue 15, bug 6 (specified): retraining sessions without a single sample
// with learning on is no_samples, and no model is written.
TEST(ProtocolContract, RetrainOfASessionWithoutLearningSamplesIsNoSamples) {
  obms_test::TempDir dir;
  auto cfg = obms_store_test::sim_config(dir);
  cfg.learning.on_at_start = false;
  obms_store_test::RecordingDaemon d(cfg);
  auto c = d.connect(proto::Role::control, "op");
  std::uint64_t tick = start_lockstep(*c);
  for (int i = 0; i < 10; ++i) step_once(*c, tick);  // idle: recorded, nothing learned
  auto stopped = c->request("session_stop");
  ASSERT_TRUE(stopped) << stopped.error().message;
  const auto session = (*stopped)["session"].get<std::int64_t>();
  auto list = c->request("session_list");
  ASSERT_TRUE(list);
  ASSERT_FALSE((*list)["sessions"].empty());
  EXPECT_GT((*list)["sessions"].back()["samples"].get<int>(), 0);
  EXPECT_EQ((*list)["sessions"].back()["learning_samples"], 0);
  auto r = c->request("retrain", {{"sessions", {session}}, {"name", "empty.json"}}, 20s);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_samples") << r.error().message;
  EXPECT_FALSE(std::filesystem::exists(dir.file("models") + "/empty.json"));
}

}  // namespace
}  // namespace obms

namespace obms {
namespace {

// Issue 27: a name or note with an ESC sequence or a newline reached rcss's
// views and the daemon's log raw. hello refuses it (bad_field naming the
// field and the byte, connection closed, as for any bad hello) ...
TEST(ProtocolContract, HelloNameWithControlCharactersIsRefused) {
  RunningDaemon d(testing::fake_config());
  auto bystander = d.connect(proto::Role::monitor, "bystander");
  ASSERT_TRUE(bystander);
  struct Case {
    const char* name_json;
    const char* message;
  };
  for (const Case& k : {Case{R"("eve\u001b[2J")", "hello.name: control character U+001B at byte 3"},
                        Case{R"("eve\n2026 info [obms] forged")", "hello.name: control character U+000A at byte 3"},
                        Case{R"("x\u009b2J")", "hello.name: control character U+009B at byte 1"},
                        Case{R"("\u007f")", "hello.name: control character U+007F at byte 0"}}) {
    RawClient c(d.port());
    ASSERT_TRUE(c.write_all(std::string(R"({"type":"hello","id":1,"version":1,"role":"monitor","name":)") + k.name_json +
                            "}\n"));
    const auto e = c.json(5s);
    EXPECT_EQ(e["error"]["code"], "bad_field") << e.dump();
    EXPECT_EQ(e["id"], 1);
    EXPECT_EQ(e["error"]["message"].get<std::string>().rfind(k.message, 0), 0u) << e.dump();
    c.line(5s);
    EXPECT_TRUE(c.eof() || c.reset()) << "a bad hello closes the connection";
  }
  // Printable UTF-8 is a fine name.
  RawClient ok(d.port());
  ASSERT_TRUE(ok.write_all(R"({"type":"hello","version":1,"role":"monitor","name":"Jürgen — 東京"})" "\n"));
  EXPECT_EQ(ok.json(5s)["type"], "welcome");
  EXPECT_TRUE((*bystander)->ping());
}

// ... and so does session_start for its note and operator (bad_field, the
// connection survives).
TEST(ProtocolContract, SessionNoteWithControlCharactersIsRefused) {
  obms_test::TempDir dir;
  obms_store_test::RecordingDaemon d(obms_store_test::sim_config(dir));
  auto c = d.connect(proto::Role::control, "op");
  ASSERT_TRUE(c);
  auto r = c->request("session_start", {{"note", "lap 1\r\x1b[1A\x1b[2Kforged"}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_field");
  EXPECT_EQ(r.error().message.rfind("session_start.note: control character U+000D at byte 5", 0), 0u)
      << r.error().message;
  r = c->request("session_start", {{"operator", "op\nx"}});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message.rfind("session_start.operator: control character U+000A at byte 2", 0), 0u)
      << r.error().message;
  r = c->request("session_start", {{"note", "lap 1, clockwise — ok"}});
  EXPECT_TRUE(r) << r.error().message;
}

}  // namespace
}  // namespace obms
