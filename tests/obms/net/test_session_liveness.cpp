// A lease holder's silence is measured by what it sends (PROTOCOL.md section
// 4): bytes that reached obms but are not read yet (a paused session, a busy
// io thread) count as heard, but only when they are new. A holder whose
// link died with its last request unread must still fall silent, or it
// would keep the lease for ever (issue 26 review, session.cpp).

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>
#include <sys/ioctl.h>

#include <chrono>
#include <thread>

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/write.hpp>

#include "obms/net/session.hpp"

namespace obms {
namespace {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

struct ManualLinkClock final : SessionHost {
  void on_message(const std::shared_ptr<Session>&, proto::Message) override {}
  void on_closed(std::uint64_t) override {}
  [[nodiscard]] bool stopping() const override { return false; }
  [[nodiscard]] common::Duration link_now() const override { return now; }
  common::Duration now{0};
};

// Waits until the kernel holds at least `bytes` unread bytes on `fd`
// (loopback delivers at once; the bound only keeps a broken run finite).
bool unread_at_least(int fd, int bytes) {
  for (int i = 0; i < 5000; ++i) {
    int n = 0;
    if (::ioctl(fd, FIONREAD, &n) == 0 && n >= bytes) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return false;
}

TEST(SessionLiveness, UnreadBytesCountAsHeardOnlyWhenNew) {
  asio::io_context io;
  tcp::acceptor acceptor(io, tcp::endpoint(asio::ip::address_v4::loopback(), 0));
  tcp::socket client(io);
  client.connect(acceptor.local_endpoint());
  tcp::socket served = acceptor.accept();
  const int served_fd = served.native_handle();

  ManualLinkClock host;
  ServerConfig config;
  // Never started: nothing reads the socket, as for a session paused
  // behind its requests in flight.
  auto session = std::make_shared<Session>(host, config, std::move(served), 1, 0.05);

  const std::string line = "{\"type\":\"ping\",\"id\":1}\n";
  asio::write(client, asio::buffer(line));
  ASSERT_TRUE(unread_at_least(served_fd, static_cast<int>(line.size())));
  host.now = common::from_seconds(1.0);
  session->hear_unread_bytes();
  EXPECT_EQ(session->heard_at(), common::from_seconds(1.0)) << "new bytes are heard";

  // The link dies: the same bytes wait, unread. Looking again later must
  // not hear them again.
  host.now = common::from_seconds(5.0);
  session->hear_unread_bytes();
  EXPECT_EQ(session->heard_at(), common::from_seconds(1.0)) << "old unread bytes are not a new sign of life";

  // More bytes come: heard.
  asio::write(client, asio::buffer(line));
  ASSERT_TRUE(unread_at_least(served_fd, static_cast<int>(2 * line.size())));
  host.now = common::from_seconds(7.0);
  session->hear_unread_bytes();
  EXPECT_EQ(session->heard_at(), common::from_seconds(7.0));
}

}  // namespace
}  // namespace obms
