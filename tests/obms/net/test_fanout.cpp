// The watchers' shared machinery (obms/net/fanout.hpp) and the
// pre-handshake admission rule (obms/net/session_manager.hpp).
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "obms/net/fanout.hpp"
#include "obms/net/session_manager.hpp"

namespace obms {
namespace {

TEST(RateDecimator, PicksEveryNthTickWithHalfATickOfSlack) {
  RateDecimator d(5.0, 0.05);  // 5 Hz out of 20 Hz
  std::vector<int> sent;
  for (int k = 0; k < 20; ++k) {
    if (d.take(k * 0.05 + (k % 2 ? 0.004 : -0.004))) sent.push_back(k);  // jitter
  }
  EXPECT_EQ(sent, (std::vector<int>{0, 4, 8, 12, 16}));
}

TEST(RateDecimator, ZeroRateSendsNothingAndANewRateStartsAtOnce) {
  RateDecimator d(0.0, 0.05);
  EXPECT_FALSE(d.take(1.0));
  d.set_rate(1.0);
  EXPECT_TRUE(d.take(1.05));
  EXPECT_FALSE(d.take(1.5));
  d.set_rate(1.0);
  EXPECT_TRUE(d.take(1.55));
}

TEST(DropOldestQueue, LosesTheOldestDroppableNeverTheKeptOnes) {
  DropOldestQueue<int> q(2);
  EXPECT_TRUE(q.push(1, true));
  EXPECT_TRUE(q.push(100, false));
  EXPECT_TRUE(q.push(2, true));
  EXPECT_FALSE(q.push(3, true));  // 1 goes
  EXPECT_EQ(q.dropped(), 1u);
  EXPECT_EQ(q.kept(), 1u);
  std::vector<int> out;
  while (!q.empty()) {
    out.push_back(q.start_front());
    q.pop_front();
  }
  EXPECT_EQ(out, (std::vector<int>{100, 2, 3}));
}

TEST(DropOldestQueue, TheItemInFlightIsNeverDropped) {
  DropOldestQueue<int> q(1);
  (void)q.push(1, true);
  EXPECT_EQ(q.start_front(), 1);  // being written
  EXPECT_TRUE(q.push(2, true));   // the bound counts waiting items only
  EXPECT_FALSE(q.push(3, true));  // 2 goes, not 1
  q.pop_front();
  EXPECT_EQ(q.start_front(), 3);
  EXPECT_EQ(q.dropped(), 1u);
}

TEST(DropOldestQueue, ClearWaitingKeepsTheLineOnTheWire) {
  DropOldestQueue<int> q(8);
  (void)q.push(1, false);
  (void)q.push(2, false);
  (void)q.push(3, true);
  (void)q.start_front();
  q.clear_waiting();
  EXPECT_EQ(q.size(), 1u);
  EXPECT_EQ(q.kept(), 1u);
  q.pop_front();
  EXPECT_TRUE(q.empty());
  EXPECT_EQ(q.kept(), 0u);
}

std::vector<PendingConnection> pending(const std::vector<std::pair<std::uint64_t, const char*>>& v) {
  std::vector<PendingConnection> p;
  for (const auto& [id, a] : v) p.push_back({id, a});
  return p;
}

TEST(ChooseEviction, NothingWhileUnderTheCaps) {
  const auto p = pending({{1, "10.0.0.1"}, {2, "10.0.0.2"}});
  EXPECT_FALSE(choose_eviction(p, "10.0.0.3", 4, 2));
  EXPECT_FALSE(choose_eviction({}, "10.0.0.3", 1, 1));
}

TEST(ChooseEviction, AnAddressAtItsCapPaysWithItsOldest) {
  const auto p = pending({{1, "10.0.0.9"}, {2, "10.0.0.1"}, {3, "10.0.0.9"}});
  EXPECT_EQ(choose_eviction(p, "10.0.0.9", 10, 2), 1u);
  EXPECT_FALSE(choose_eviction(p, "10.0.0.1", 10, 2));
}

TEST(ChooseEviction, AtTheTotalCapTheAddressWithTheMostPays) {
  // A flood from .9 and one honest client from .1 that has not said hello yet:
  // a newcomer from .5 closes the flood's oldest, never the honest one.
  const auto p = pending({{1, "10.0.0.1"}, {2, "10.0.0.9"}, {3, "10.0.0.9"}, {4, "10.0.0.9"}});
  EXPECT_EQ(choose_eviction(p, "10.0.0.5", 4, 16), 2u);
}

}  // namespace
}  // namespace obms
