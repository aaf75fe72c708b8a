// The client library against a scripted server on a loopback socket: what it
// delivers is what the typed decoders make of the server's lines, including
// telemetry's session and replay fields (which it once could not decode).

#include <gtest/gtest.h>

#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "proto/client.hpp"

namespace {

using namespace std::chrono_literals;
using proto::Json;

// Accepts one connection, reads the hello, writes `lines` and waits for the
// client to hang up (so nothing is cut off by an early close).
class ScriptedServer {
 public:
  explicit ScriptedServer(std::vector<std::string> lines) {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;  // any free port
    EXPECT_EQ(::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
    EXPECT_EQ(::listen(listen_fd_, 1), 0);
    socklen_t len = sizeof a;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this, lines = std::move(lines)] { serve(lines); });
  }
  ~ScriptedServer() {
    if (thread_.joinable()) thread_.join();
    ::close(listen_fd_);
  }
  ScriptedServer(const ScriptedServer&) = delete;
  ScriptedServer& operator=(const ScriptedServer&) = delete;

  [[nodiscard]] std::uint16_t port() const { return port_; }

 private:
  void serve(const std::vector<std::string>& lines) {
    const int fd = ::accept(listen_fd_, nullptr, nullptr);
    if (fd < 0) return;
    char c = 0;
    while (::recv(fd, &c, 1, 0) == 1 && c != '\n') {
    }
    for (const auto& l : lines) {
      const std::string line = l + "\n";
      (void)::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
    }
    char buf[256];
    while (::recv(fd, buf, sizeof buf, 0) > 0) {
    }
    ::close(fd);
  }

  int listen_fd_ = -1;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

// PROTOCOL.md section 3's example welcome (joined).
const std::string kWelcome =
    R"({"type":"welcome","version":1,"server":"obms/0.1.0","client_id":3,"role":"monitor",)"
    R"("lease":false,"control_rate_hz":20.0,"clock":"lockstep","hal":"sim","simulated":true,)"
    R"("world":"corridor","deadman_s":0.5,"max_line_bytes":65536,)"
    R"("modes":["idle","teleop","autonomous","estop","fault"],)"
    R"("robot":{"sonar_count":2,"sonar_angles_deg":[-30,30],"sonar_min_m":[0.1,0.1],"sonar_max_m":[3.0,3.0],)"
    R"("has_compass":true,"wheel_radius_m":0.08,"wheel_base_m":0.4,"max_wheel_speed_rad_s":8.0},)"
    R"("limits":{"max_wheel_speed_rad_s":6.0,"max_wheel_accel_rad_s2":12.0}})";

Json replay_telemetry(std::uint64_t tick) {
  proto::Telemetry t;
  t.tick = tick;
  t.t_s = 0.05 * static_cast<double>(tick);
  t.mode = "replay";
  t.sonar_m = {1.0, 2.0};
  t.has_store = true;
  t.session_id = 12;
  t.replay = proto::ReplayInfo{4, 1203, 60.15, "teleop", 2.0, 1203, 2400};
  t.dropped = 3;
  return proto::to_json(t);
}

TEST(ClientDecode, TelemetryDuringReplayKeepsSessionAndReplay) {
  Json broken = replay_telemetry(1);
  broken.erase("sonar_m");
  ScriptedServer server({kWelcome, broken.dump(), replay_telemetry(2).dump(),
                         R"({"type":"event","event":"replay_end","session":4,"played":2400,"reason":"finished"})",
                         R"({"type":"error","id":null,"error":{"code":"stale_command","message":"drive.seq 3 is not newer"}})"});
  proto::ClientOptions o;
  o.port = server.port();
  o.timeout = 5s;
  auto client = proto::Client::connect(o);
  ASSERT_TRUE(client) << client.error().message;
  EXPECT_EQ((*client)->welcome().sonar_angles_deg, (std::vector<double>{-30, 30}));
  EXPECT_FALSE((*client)->welcome().drive_modes);

  auto t = (*client)->next_telemetry(5s);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->tick, 2u);  // tick 1 could not be decoded
  EXPECT_TRUE(t->has_store);
  EXPECT_EQ(t->session_id, std::optional<std::uint64_t>(12));
  ASSERT_TRUE(t->replay);
  EXPECT_EQ(*t->replay, (proto::ReplayInfo{4, 1203, 60.15, "teleop", 2.0, 1203, 2400}));
  EXPECT_EQ(t->dropped, 3u);

  EXPECT_EQ((*client)->telemetry_rejected(), 1u);
  const auto why = (*client)->last_telemetry_error();
  ASSERT_TRUE(why);
  EXPECT_NE(why->message.find("telemetry.sonar_m"), std::string::npos) << why->message;

  auto e = (*client)->next_event(5s);
  ASSERT_TRUE(e);
  auto typed = e->decode_event();
  ASSERT_TRUE(typed) << typed.error().message;
  EXPECT_EQ(std::get<proto::ReplayEndEvent>(*typed), (proto::ReplayEndEvent{4, 2400, "finished"}));
  EXPECT_EQ(e->decode_error().error().code, "unknown_type");  // an event is not an error line

  auto err = (*client)->next_event(5s);
  ASSERT_TRUE(err);
  EXPECT_EQ(err->name, "error");
  auto typed_error = err->decode_error();
  ASSERT_TRUE(typed_error) << typed_error.error().message;
  EXPECT_EQ(typed_error->code, proto::ErrorCode::stale_command);
  EXPECT_FALSE(typed_error->id);
  EXPECT_EQ(err->decode_event().error().code, "unknown_type");
  (*client)->close();
}

TEST(ClientDecode, MalformedWelcomeFailsTheConnectNamingTheField) {
  Json w = Json::parse(kWelcome);
  w["robot"].erase("wheel_base_m");
  ScriptedServer server({w.dump()});
  proto::ClientOptions o;
  o.port = server.port();
  o.timeout = 5s;
  auto client = proto::Client::connect(o);
  ASSERT_FALSE(client);
  EXPECT_EQ(client.error().code, "missing_field");
  EXPECT_NE(client.error().message.find("welcome.robot.wheel_base_m"), std::string::npos) << client.error().message;
}

// Issue 27: a peer that answers hello with another protocol is not_obms
// (rcss: exit 3), naming the address and what came back, not a lost link.
TEST(ClientDecode, PeerSpeakingAnotherProtocolIsNotObms) {
  for (const std::vector<std::string>& reply :
       {std::vector<std::string>{"HTTP/1.1 400 Bad Request\r", "Content-Length: 0\r", "\r"},
        std::vector<std::string>{R"({"type":"greeting"})"}}) {
    ScriptedServer server(reply);
    proto::ClientOptions o;
    o.host = "127.0.0.1";
    o.port = server.port();
    o.timeout = 5s;
    auto client = proto::Client::connect(o);
    ASSERT_FALSE(client);
    EXPECT_EQ(client.error().code, "not_obms");
    EXPECT_EQ(client.error().message.rfind("the peer at 127.0.0.1:" + std::to_string(server.port()) +
                                               " does not speak the obms protocol (it sent '",
                                           0),
              0u)
        << client.error().message;
  }
}

}  // namespace
