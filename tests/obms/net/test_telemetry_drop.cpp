// The drop-oldest-telemetry rule end to end: a monitor that really stalls
// (a raw TCP client with a tiny receive buffer that stops reading, against a
// server with a small send buffer, so the kernel buffers fill and the
// backlog lands in obms's bounded queue) must not slow the other clients or
// the control loop, and when it reads again it must get the newest
// telemetry (the oldest was dropped, `dropped` grew) and every reply.
//
// Rates are compared in control ticks, not wall time, so a loaded machine
// cannot make this flaky; the stall itself is a real-time pause.
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <set>

#include "tests/obms/daemon_fixture.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

// A client that speaks the protocol by hand and can stop reading.
class StallingClient {
 public:
  StallingClient(std::uint16_t port, int rcvbuf_bytes) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    // Before connect, so the advertised window is small from the start.
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf_bytes, sizeof rcvbuf_bytes);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(port);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~StallingClient() { ::close(fd_); }
  StallingClient(const StallingClient&) = delete;
  StallingClient& operator=(const StallingClient&) = delete;

  [[nodiscard]] bool ok() const { return ok_; }
  bool send(const std::string& line) {
    const std::string s = line + "\n";
    return ::send(fd_, s.data(), s.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(s.size());
  }
  /// Next message, waiting up to timeout; null on timeout or EOF.
  proto::Json next(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto l = buf_.next_line()) return proto::Json::parse(*l);
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
      if (left <= 0) return {};
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      char b[8192];
      const ssize_t n = ::recv(fd_, b, sizeof b, 0);
      if (n <= 0) return {};
      buf_.feed(std::string_view(b, static_cast<std::size_t>(n)));
    }
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
  proto::LineBuffer buf_{1 << 20};
};

TEST(TelemetryDrop, StalledMonitorGetsNewestTelemetryAndAllRepliesWhileOthersKeepTheirRate) {
  auto cfg = testing::fake_config();
  cfg.control.rate_hz = 200.0;
  cfg.server.send_queue_telemetry = 8;
  cfg.server.send_buffer_bytes = 4096;
  RunningDaemon d(cfg);

  StallingClient stalled(d.port(), 2048);
  ASSERT_TRUE(stalled.ok());
  ASSERT_TRUE(stalled.send(R"({"type":"hello","version":1,"role":"monitor","name":"stalled"})"));
  ASSERT_EQ(stalled.next(5s)["type"], "welcome");
  ASSERT_TRUE(stalled.send(R"({"type":"subscribe","id":1,"rate_hz":200})"));

  auto healthy = d.connect(proto::Role::monitor, "healthy");
  ASSERT_TRUE(healthy);
  ASSERT_TRUE((*healthy)->subscribe(50.0));  // every 4th tick at 200 Hz
  auto first = (*healthy)->next_telemetry(5s);
  ASSERT_TRUE(first);
  const std::uint64_t stall_start_tick = first->tick;

  // The stall: `stalled` reads nothing for a while, and meanwhile sends
  // requests whose replies must survive. The healthy monitor keeps reading.
  std::vector<std::uint64_t> healthy_ticks;
  std::uint64_t healthy_dropped = 0;
  const std::set<int> request_ids = {101, 102, 103, 104, 105};
  auto next_id = request_ids.begin();
  const auto stall_end = std::chrono::steady_clock::now() + 2s;
  while (std::chrono::steady_clock::now() < stall_end) {
    auto t = (*healthy)->next_telemetry(2s);
    ASSERT_TRUE(t) << "the healthy monitor starved while another client stalled";
    healthy_ticks.push_back(t->tick);
    healthy_dropped = std::max(healthy_dropped, t->dropped);
    if (next_id != request_ids.end() && healthy_ticks.size() % 20 == 0) {
      ASSERT_TRUE(stalled.send(R"({"type":"status","id":)" + std::to_string(*next_id) + "}"));
      ++next_id;
    }
  }
  while (next_id != request_ids.end()) ASSERT_TRUE(stalled.send(R"({"type":"status","id":)" + std::to_string(*next_id++) + "}"));
  const std::uint64_t resume_tick = healthy_ticks.back();

  // (b) the control loop kept ticking through the stall: 2 s at 200 Hz is
  // 400 ticks; at least a quarter of them, however loaded the machine.
  ASSERT_GT(resume_tick - stall_start_tick, 100u);
  // (a) the healthy monitor lost nothing and got its rate in control time:
  // one telemetry per 4 ticks, coalesced at most to every 8th on average.
  EXPECT_EQ(healthy_dropped, 0u);
  const double mean_gap = static_cast<double>(healthy_ticks.back() - healthy_ticks.front()) /
                          static_cast<double>(healthy_ticks.size() - 1);
  EXPECT_LE(mean_gap, 8.0) << healthy_ticks.size() << " telemetry over " << (healthy_ticks.back() - healthy_ticks.front())
                           << " ticks";
  EXPECT_TRUE((*healthy)->ping());

  // (c) the stalled client reads again. It gets what the kernel buffered
  // (the start of the stall), then the newest telemetry; the middle is gone.
  std::vector<std::uint64_t> ticks;
  std::vector<std::uint64_t> dropped;
  std::set<int> replies;
  int subscribe_replies = 0;
  const auto read_deadline = std::chrono::steady_clock::now() + 10s;
  while (std::chrono::steady_clock::now() < read_deadline &&
         (replies.size() < request_ids.size() || ticks.empty() || ticks.back() < resume_tick)) {
    const auto m = stalled.next(2s);
    ASSERT_FALSE(m.is_null()) << "the stalled client was closed or got nothing after " << ticks.size() << " telemetry";
    if (m["type"] == "telemetry") {
      ticks.push_back(m["tick"].get<std::uint64_t>());
      dropped.push_back(m["dropped"].get<std::uint64_t>());
    } else if (m["type"] == "reply" && m.contains("id")) {
      const int id = m["id"].get<int>();
      if (id == 1) ++subscribe_replies;
      else EXPECT_TRUE(replies.insert(id).second) << "reply " << id << " twice";
    }
  }
  EXPECT_EQ(subscribe_replies, 1);
  EXPECT_EQ(replies, request_ids) << "replies must never be lost";
  ASSERT_GE(ticks.size(), 2u);
  ASSERT_GE(ticks.back(), resume_tick) << "the newest telemetry never arrived";
  // Far fewer lines than the ~1 per tick of the stall reached it ...
  const std::uint64_t produced = resume_tick - stall_start_tick;
  const auto before_resume =
      static_cast<std::uint64_t>(std::count_if(ticks.begin(), ticks.end(), [&](std::uint64_t t) { return t < resume_tick; }));
  EXPECT_LT(before_resume, produced / 2) << "the stalled client got most of the old telemetry: nothing was dropped";
  // ... because the oldest queued were dropped: one big jump in tick, after
  // which come lines from the end of the stall, and `dropped` counts them.
  std::uint64_t biggest_jump = 0;
  std::size_t jump_at = 0;
  for (std::size_t i = 1; i < ticks.size(); ++i) {
    EXPECT_GT(ticks[i], ticks[i - 1]) << "telemetry out of order";
    if (ticks[i] - ticks[i - 1] > biggest_jump) {
      biggest_jump = ticks[i] - ticks[i - 1];
      jump_at = i;
    }
  }
  EXPECT_GT(biggest_jump, produced / 2) << "no gap: the oldest telemetry was not what got dropped";
  EXPECT_GE(ticks[jump_at] + 2 * cfg.server.send_queue_telemetry + 20, resume_tick)
      << "what came after the gap is not the newest telemetry";
  EXPECT_GT(dropped.back(), dropped.front());
  EXPECT_GE(dropped.back() - dropped.front(), produced / 2);
}

}  // namespace
}  // namespace obms
