// The child of the crash test: records generated samples (support.hpp) at
// about 1 kHz into a new session until it is killed, and after every batch
// of offers prints "offered <tick> committed <tick>" on stdout, so the
// parent knows what the Store had committed when the SIGKILL landed.
// Stops by itself after 30 s so a lost parent never leaves it running.

#include <chrono>
#include <cstdio>
#include <thread>

#include "store/store.hpp"
#include "support.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: store_crash_writer DB\n");
    return 2;
  }
  auto s = store::Store::open(argv[1]);
  if (!s) {
    std::fprintf(stderr, "%s\n", s.error().message.c_str());
    return 1;
  }
  if (!(*s)->start_session({"crash-test", "killed at a random moment", "{}", "{}", "{}", std::nullopt, {}})) return 1;
  const auto start = std::chrono::steady_clock::now();
  for (std::uint64_t tick = 0; std::chrono::steady_clock::now() - start < std::chrono::seconds(30); ++tick) {
    // Refused samples are retried: the test checks for a contiguous prefix.
    while (!(*s)->offer(store_test::make_sample(tick))) std::this_thread::sleep_for(std::chrono::microseconds(100));
    if (tick % 10 == 9) {
      const auto st = (*s)->stats();
      std::printf("offered %llu committed %lld\n", static_cast<unsigned long long>(tick),
                  st.last_committed_tick ? static_cast<long long>(*st.last_committed_tick) : -1LL);
      std::fflush(stdout);
      std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<std::int64_t>(tick + 1) * 1000));
    }
  }
  return 0;
}
