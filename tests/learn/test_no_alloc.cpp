// The control loop's learn()/predict() never touch the heap once storage is
// reserved (STYLE.md: cyclic code never allocates). Counted with the global
// operator new of tests/support/alloc_counter, so this lives in its own binary.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "learn/ran.hpp"
#include "tests/support/alloc_counter.hpp"

namespace {

TEST(RanNoAlloc, LearnAndPredictDoNotAllocateInSteadyStateOrWithinReserve) {
  learn::RanParams p;
  p.prune = true;  // the pruning bookkeeping must not allocate either
  learn::Ran net(8, 2, p);
  net.reserve(2000);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  double x[8];
  double y[2];
  double out[2];
  const obms_test::AllocCounter counter;  // learn/ is single-threaded: this thread sees every call
  std::size_t allocated = 0;
  for (int i = 0; i < 3000; ++i) {
    for (double& v : x) v = u(rng);
    y[0] = std::sin(x[0] + x[1]);
    y[1] = std::cos(x[2] * x[3]);
    allocated += net.learn(x, y).allocated ? 1 : 0;
    net.predict(x, out);
  }
  const long during = static_cast<long>(counter.allocations());
  EXPECT_GT(allocated, 10u);  // units were added, within the reserve
  EXPECT_LE(net.units(), 2000u);
  EXPECT_EQ(during, 0);
  // Sanity check that the counter counts.
  const obms_test::AllocCounter probe_counter;
  auto* probe = new int(3);
  EXPECT_EQ(probe_counter.allocations(), 1u);
  delete probe;
}

}  // namespace
