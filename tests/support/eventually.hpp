#pragma once
// obms_test::eventually(): polls a condition until it holds or a timeout
// passes. Only for waiting on another thread or process (an emulator, a
// child binary); the timeout is a generous upper bound, never a claim about
// how fast something happens (timing claims belong in benchmarks).
//
//   ASSERT_TRUE(obms_test::eventually([&] { return robot.read(...) == hal::Status::ok; }));
//   ASSERT_TRUE(obms_test::eventually([&] { return child.exited(); }, 20s));
//
// Header only; include as "tests/support/eventually.hpp".

#include <chrono>
#include <functional>
#include <thread>

namespace obms_test {

/// The default upper bound of eventually().
inline constexpr std::chrono::milliseconds kEventuallyTimeout{3000};
/// How long eventually() sleeps between two checks.
inline constexpr std::chrono::milliseconds kEventuallyPoll{5};

/// True as soon as `condition()` returns true; false when it still does not
/// after `timeout` (it is checked once more at the end).
inline bool eventually(const std::function<bool()>& condition, std::chrono::milliseconds timeout = kEventuallyTimeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::sleep_for(kEventuallyPoll);
  }
  return condition();
}

}  // namespace obms_test
