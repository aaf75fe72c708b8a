// The io -> control hand-over keeps a connection's order (PROTOCOL.md
// sections 2 and 10): a lock-step acknowledgement counts only once the
// requests sent before it are taken, and those sent after it stay for the
// next wait phase, after the tick the step released.
#include <gtest/gtest.h>

#include "obms/blackboard.hpp"

namespace obms {
namespace {

LoopRequest request(std::uint64_t client, std::uint64_t id) {
  LoopRequest r;
  r.client_id = client;
  r.id = id;
  r.command = SimPlaceCmd{};
  return r;
}

TEST(BlackboardOrder, AStepCountsAfterTheRequestsBeforeItAndBeforeThoseAfterIt) {
  Blackboard b;
  b.push_request(request(1, 10));
  b.ack_tick(1, 5);
  b.push_request(request(1, 11));
  EXPECT_EQ(b.acked_tick(1), 0u);  // not before the control thread took request 10
  auto first = b.take_requests();
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(first.front().id, 10u);
  EXPECT_EQ(b.acked_tick(1), 5u);
  auto second = b.take_requests();
  ASSERT_EQ(second.size(), 1u);
  EXPECT_EQ(second.front().id, 11u);
}

TEST(BlackboardOrder, AStepAloneCountsAtTheNextTake) {
  Blackboard b;
  b.ack_tick(2, 7);
  EXPECT_TRUE(b.take_requests().empty());
  EXPECT_EQ(b.acked_tick(2), 7u);
  EXPECT_EQ(b.acked_tick(3), 0u);
  b.ack_tick(2, 6);  // older: ignored
  (void)b.take_requests();
  EXPECT_EQ(b.acked_tick(2), 7u);
}

}  // namespace
}  // namespace obms
