#pragma once
// obms_test::AllocCounter: counts the calls of the global operator new (all
// forms: plain, array, nothrow, aligned) made on the calling thread, for the
// tests of STYLE.md's "cyclic code never allocates".
//
//   obms_test::AllocCounter counter;          // counting from here
//   ... the cyclic calls ...
//   EXPECT_EQ(counter.allocations(), 0U);
//
// Only the calling thread counts, so helper threads (an emulator, the
// firmware behind a socketpair) do not disturb the figure.
//
// The counting operator new lives in alloc_counter.cpp, built as the object
// library obms_test_alloc_counter. Linking it replaces operator new for the
// whole binary, so a test that uses it gets a binary of its own:
//
//   obms_test(test_x_no_alloc SOURCES test_no_alloc.cpp DEPS obms_x obms_test_alloc_counter)

#include <cstddef>

namespace obms_test {

class AllocCounter {
 public:
  /// Starts counting at zero.
  AllocCounter() noexcept;
  /// Allocations made on this thread since construction or the last reset().
  [[nodiscard]] std::size_t allocations() const noexcept;
  /// Starts again at zero.
  void reset() noexcept;

 private:
  std::size_t start_;
};

}  // namespace obms_test
