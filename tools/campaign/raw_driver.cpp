#include "tools/campaign/raw_driver.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace campaign {

using Clock = std::chrono::steady_clock;

RawDriver::~RawDriver() { close(); }

void RawDriver::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

common::Result<void> RawDriver::connect(std::uint16_t port, const std::string& host, std::chrono::milliseconds timeout) {
  close();
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(port);
  if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1) return common::fail("connect", "not an IPv4 address: " + host);
  fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd_ < 0) return common::fail("socket", std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    if (errno != EINPROGRESS) return common::fail("connect", host + ": " + std::strerror(errno));
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, static_cast<int>(timeout.count())) <= 0)
      return common::fail("connect", host + ": no answer within " + std::to_string(timeout.count()) + " ms");
    int err = 0;
    socklen_t len = sizeof err;
    ::getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
    if (err != 0) return common::fail("connect", host + ": " + std::strerror(err));
  }
  // Blocking from here on: writes are small, reads go through poll().
  ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) & ~O_NONBLOCK);
  return {};
}

common::Result<proto::Json> RawDriver::hello(const proto::Json& hello, std::chrono::milliseconds timeout) {
  if (auto r = write_line(hello.dump()); !r) return r.error();
  return next_line(timeout);
}

common::Result<void> RawDriver::start(std::uint16_t port, const std::string& name) {
  if (auto r = connect(port); !r) return r;
  auto welcome = hello(proto::Json{{"type", "hello"}, {"version", 1}, {"role", "control"}, {"name", name}, {"takeover", true}});
  if (!welcome) return welcome.error();
  if ((*welcome).value("type", "") != "welcome") return common::fail("error", (*welcome).dump());
  client_id_ = (*welcome).value("client_id", std::uint64_t{0});
  if (auto r = write_line(R"({"type":"set_mode","id":1,"mode":"teleop"})"); !r) return r;
  const auto deadline = Clock::now() + std::chrono::seconds(10);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) return common::fail("timeout", "no answer to set_mode within 10 s");
    auto line = next_line(left);
    if (!line) return line.error();
    const proto::Json& j = *line;
    if (j.value("type", "") == "error" && (j["id"].is_null() || j["id"] == 1)) return common::fail("error", j.dump());
    if (j.contains("id") && j["id"] == 1) {
      if (j.value("type", "") != "reply") return common::fail("set_mode", j.dump());
      return {};
    }
  }
}

common::Result<void> RawDriver::drive(double left, double right) {
  return write_line(proto::Json{{"type", "drive"}, {"seq", ++seq_}, {"left", left}, {"right", right}}.dump());
}

void RawDriver::reset() {
  if (fd_ < 0) return;
  const linger l{1, 0};
  ::setsockopt(fd_, SOL_SOCKET, SO_LINGER, &l, sizeof l);
  close();
}

void RawDriver::finish() {
  if (fd_ >= 0) ::shutdown(fd_, SHUT_WR);
}

common::Result<void> RawDriver::write_line(std::string line) {
  if (fd_ < 0) return common::fail("send", "not connected");
  line += '\n';
  std::size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + done, line.size() - done, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return common::fail("send", std::strerror(errno));
    }
    done += static_cast<std::size_t>(n);
  }
  return {};
}

common::Result<proto::Json> RawDriver::next_line(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    for (auto nl = buffer_.find('\n'); nl != std::string::npos; nl = buffer_.find('\n')) {
      const std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      auto j = proto::Json::parse(line, nullptr, false);
      if (!j.is_discarded() && j.is_object()) return j;
    }
    if (fd_ < 0) return common::fail("disconnected", "not connected");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return common::fail("timeout", "no line from obms within " + std::to_string(timeout.count()) + " ms");
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
    char chunk[4096];
    const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
    if (n <= 0) return common::fail("disconnected", "obms closed the connection");
    buffer_.append(chunk, static_cast<std::size_t>(n));
  }
}

}  // namespace campaign
