// obms/net/watcher_feed: the hand-over from the TCP server's io thread to
// the watchers' thread (issue 27). In order, never waiting, bounded.
#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <boost/asio.hpp>

#include "obms/net/watcher_feed.hpp"

namespace obms {
namespace {

proto::Telemetry tick(std::uint64_t n) {
  proto::Telemetry t;
  t.tick = n;
  return t;
}

// A watcher that writes down what it gets: "t<tick>" and "e<n>".
struct Log {
  std::vector<std::string> seen;
  WatcherFeed::Sink sink() {
    return {[this](const proto::Telemetry& t) { seen.push_back("t" + std::to_string(t.tick)); },
            [this](const proto::Json& e) { seen.push_back("e" + std::to_string(e.at("n").get<int>())); }};
  }
};

TEST(WatcherFeed, DeliversInOrderToEveryWatcherWithOneDrainPosted) {
  std::vector<std::function<void()>> posted;  // the watchers' thread, run by hand
  Log a, b;
  WatcherFeed feed([&](std::function<void()> f) { posted.push_back(std::move(f)); }, {a.sink(), b.sink()});
  feed.tick(tick(1));
  feed.event(proto::Json{{"n", 1}});
  feed.tick(tick(2));
  ASSERT_EQ(posted.size(), 1u) << "one drain for what arrived before it ran";
  posted[0]();
  const std::vector<std::string> want{"t1", "e1", "t2"};
  EXPECT_EQ(a.seen, want);
  EXPECT_EQ(b.seen, want);
  feed.event(proto::Json{{"n", 2}});
  ASSERT_EQ(posted.size(), 2u) << "after a drain, the next item posts again";
  posted[1]();
  EXPECT_EQ(a.seen.back(), "e2");
}

TEST(WatcherFeed, WatchersBehindLoseTheOldestTicksNotTheNewest) {
  std::vector<std::function<void()>> posted;
  Log a;
  WatcherFeed feed([&](std::function<void()> f) { posted.push_back(std::move(f)); }, {a.sink()}, /*max_ticks=*/2,
                   /*max_events=*/2);
  for (std::uint64_t n = 1; n <= 5; ++n) feed.tick(tick(n));
  for (int n = 1; n <= 3; ++n) feed.event(proto::Json{{"n", n}});
  EXPECT_EQ(feed.dropped_ticks(), 3u);
  EXPECT_EQ(feed.dropped_events(), 1u);
  ASSERT_EQ(posted.size(), 1u);
  posted[0]();
  EXPECT_EQ(a.seen, (std::vector<std::string>{"t4", "t5", "e2", "e3"}));
}

// A real watchers' thread (as in Daemon): every item arrives, in order; run
// under TSan by the threaded suites.
TEST(WatcherFeed, ARealThreadGetsEverythingInOrder) {
  boost::asio::io_context io;
  auto work = boost::asio::make_work_guard(io);
  Log a;
  WatcherFeed feed([&](std::function<void()> f) { boost::asio::post(io, std::move(f)); }, {a.sink()}, 100000, 100000);
  std::thread watchers([&] { io.run(); });
  for (std::uint64_t n = 1; n <= 2000; ++n) {
    feed.tick(tick(n));
    if (n % 100 == 0) feed.event(proto::Json{{"n", static_cast<int>(n)}});
  }
  boost::asio::post(io, [&] { work.reset(); });  // after every drain posted so far
  watchers.join();
  ASSERT_EQ(a.seen.size(), 2020u);
  EXPECT_EQ(a.seen.front(), "t1");
  EXPECT_EQ(a.seen.back(), "e2000");
  EXPECT_EQ(feed.dropped_ticks(), 0u);
}

}  // namespace
}  // namespace obms
