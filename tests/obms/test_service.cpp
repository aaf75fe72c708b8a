// The real binary as systemd runs it: READY=1 / WATCHDOG=1 / STATUS= on a
// fake NOTIFY_SOCKET the test binds, and SIGTERM -> wheels zeroed, clients
// told, exit 0.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <netinet/in.h>
#include <unistd.h>

#include <fcntl.h>
#include <sqlite3.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "proto/client.hpp"

namespace {

using namespace std::chrono_literals;

TEST(Service, NotifiesSystemdAndStopsCleanlyOnSigterm) {
  const std::string sock_path = ::testing::TempDir() + "/obms-notify-" + std::to_string(::getpid());
  ::unlink(sock_path.c_str());
  const int ns = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(ns, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  std::snprintf(a.sun_path, sizeof a.sun_path, "%s", sock_path.c_str());
  ASSERT_EQ(::bind(ns, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  timeval tv{10, 0};
  ::setsockopt(ns, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);

  // Pick a free port by binding 0 and releasing it.
  const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in pa{};
  pa.sin_family = AF_INET;
  pa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(probe, reinterpret_cast<sockaddr*>(&pa), sizeof pa);
  socklen_t len = sizeof pa;
  ::getsockname(probe, reinterpret_cast<sockaddr*>(&pa), &len);
  const int port = ntohs(pa.sin_port);
  ::close(probe);

  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setenv("NOTIFY_SOCKET", sock_path.c_str(), 1);
    ::setenv("WATCHDOG_USEC", "200000", 1);
    const std::string bin = std::string(OBMS_BINARY_DIR) + "/bin/obms";
    const std::string listen = "127.0.0.1:" + std::to_string(port);
    ::execl(bin.c_str(), bin.c_str(), "--hal", "fake", "--listen", listen.c_str(), "--log-level", "warn",
            static_cast<char*>(nullptr));
    ::_exit(127);
  }
  auto next_notify = [&]() -> std::string {
    char buf[512];
    const ssize_t n = ::recv(ns, buf, sizeof buf, 0);
    return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : std::string();
  };
  bool ready = false;
  bool watchdog = false;
  for (int i = 0; i < 50 && !(ready && watchdog); ++i) {
    const std::string msg = next_notify();
    if (msg.empty()) break;
    if (msg.find("READY=1") != std::string::npos) {
      ready = true;
      EXPECT_NE(msg.find("STATUS=mode: idle"), std::string::npos) << msg;
    }
    watchdog = watchdog || msg.find("WATCHDOG=1") != std::string::npos;
  }
  EXPECT_TRUE(ready) << "obms must send READY=1 once it serves";
  EXPECT_TRUE(watchdog) << "the control loop must send WATCHDOG=1";

  proto::ClientOptions o;
  o.port = static_cast<std::uint16_t>(port);
  o.role = proto::Role::control;
  o.name = "svc-test";
  auto c = proto::Client::connect(o);
  ASSERT_TRUE(c) << c.error().message;
  ASSERT_TRUE((*c)->set_mode("teleop"));
  bool status_teleop = false;
  for (int i = 0; i < 20 && !status_teleop; ++i) status_teleop = next_notify().find("STATUS=mode: teleop") != std::string::npos;
  EXPECT_TRUE(status_teleop);

  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  auto ev = (*c)->wait_event("shutdown", 10s);
  ASSERT_TRUE(ev) << "clients must be told";
  EXPECT_EQ(ev->body["reason"], "SIGTERM");
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
  ::close(ns);
  ::unlink(sock_path.c_str());
}

}  // namespace

namespace {

/// Runs the obms binary with `args` to its end; its exit status.
int run_obms(const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    const std::string bin = std::string(OBMS_BINARY_DIR) + "/bin/obms";
    std::vector<char*> argv{const_cast<char*>(bin.c_str())};
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    const int devnull = ::open("/dev/null", O_WRONLY);
    ::dup2(devnull, 1);
    ::dup2(devnull, 2);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::int64_t session_rows(const std::string& db) {
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(h);
    return -1;
  }
  sqlite3_stmt* st = nullptr;
  std::int64_t n = -1;
  if (sqlite3_prepare_v2(h, "SELECT count(*) FROM sessions", -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW) {
    n = sqlite3_column_int64(st, 0);
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return n;
}

// Issue 26, bug 6: a port in use fails the start before the recording opens
// a session, so the database holds no empty one.
TEST(Service, APortInUseLeavesNoEmptySession) {
  const int taken = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in pa{};
  pa.sin_family = AF_INET;
  pa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(taken, reinterpret_cast<sockaddr*>(&pa), sizeof pa), 0);
  ASSERT_EQ(::listen(taken, 1), 0);
  socklen_t len = sizeof pa;
  ::getsockname(taken, reinterpret_cast<sockaddr*>(&pa), &len);
  const std::string db = ::testing::TempDir() + "/obms-port-in-use-" + std::to_string(::getpid()) + ".sqlite";
  ::unlink(db.c_str());
  const int code = run_obms({"--hal", "fake", "--listen", "127.0.0.1:" + std::to_string(ntohs(pa.sin_port)), "--db", db});
  ::close(taken);
  EXPECT_NE(code, 0);
  EXPECT_EQ(session_rows(db), 0) << "an empty session was left in " << db;
  ::unlink(db.c_str());
}

// Issue 27: a monitor token without a control token beyond loopback stops
// obms before it opens the database.
TEST(Service, AMonitorTokenAloneBeyondLoopbackRefusesToStart) {
  const std::string dir = ::testing::TempDir();
  const std::string toml = dir + "/obms-monitor-only-" + std::to_string(::getpid()) + ".toml";
  const std::string db = dir + "/obms-monitor-only-" + std::to_string(::getpid()) + ".sqlite";
  {
    std::FILE* f = std::fopen(toml.c_str(), "w");
    ASSERT_NE(f, nullptr);
    std::fputs("[server]\nlisten = \"0.0.0.0:0\"\n[auth]\nmonitor_token = \"watch-only\"\n", f);
    std::fclose(f);
  }
  ::unlink(db.c_str());
  EXPECT_EQ(run_obms({"--config", toml, "--hal", "fake", "--db", db}), 2);
  EXPECT_NE(::access(db.c_str(), F_OK), 0) << "the database was created before the refusal";
  ::unlink(toml.c_str());
}

}  // namespace
