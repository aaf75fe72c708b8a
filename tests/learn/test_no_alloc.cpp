// The control loop's learn()/predict() never touch the heap once storage is
// reserved (STYLE.md: cyclic code never allocates). Counted with a global
// operator new, so this lives in its own binary.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "learn/ran.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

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
  const long before = g_allocations.load();
  std::size_t allocated = 0;
  for (int i = 0; i < 3000; ++i) {
    for (double& v : x) v = u(rng);
    y[0] = std::sin(x[0] + x[1]);
    y[1] = std::cos(x[2] * x[3]);
    allocated += net.learn(x, y).allocated ? 1 : 0;
    net.predict(x, out);
  }
  const long during = g_allocations.load() - before;
  EXPECT_GT(allocated, 10u);  // units were added, within the reserve
  EXPECT_LE(net.units(), 2000u);
  EXPECT_EQ(during, 0);
  // Sanity check that the counter counts.
  const long mark = g_allocations.load();
  auto* probe = new int(3);
  EXPECT_EQ(g_allocations.load() - mark, 1);
  delete probe;
}

}  // namespace
