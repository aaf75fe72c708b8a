// The shared test helpers themselves: TempDir, eventually(), AllocCounter.
// Own binary: it links the counting global operator new.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <thread>

#include "tests/support/alloc_counter.hpp"
#include "tests/support/eventually.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

TEST(TempDir, IsAFreshDirectoryRemovedWithItsContents) {
  fs::path where;
  {
    const obms_test::TempDir dir("obms-support-test");
    where = dir.dir();
    ASSERT_TRUE(fs::is_directory(where));
    EXPECT_TRUE(fs::is_empty(where));
    EXPECT_EQ(where.filename().string().rfind("obms-support-test-", 0), 0u) << where;
    EXPECT_EQ(dir.file("a.txt"), (where / "a.txt").string());
    EXPECT_FALSE(fs::exists(dir.file("a.txt")));  // file() only names it
    fs::create_directories(where / "sub");
    std::ofstream(where / "sub" / "b") << "x";
    const obms_test::TempDir other;
    EXPECT_NE(other.dir(), where);
  }
  EXPECT_FALSE(fs::exists(where));
}

TEST(TempDir, WriteSetsTheTextAndTheMode) {
  const obms_test::TempDir dir;
  const std::string token = dir.write("token", "s3cret\n");
  EXPECT_EQ(token, dir.file("token"));
  std::ifstream in(token);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "s3cret");
  struct stat st {};
  ASSERT_EQ(::stat(token.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat(dir.write("open", "x", 0644).c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0644u);
}

TEST(Eventually, SeesAConditionSetByAnotherThread) {
  std::atomic<bool> done{false};
  std::thread t([&] {
    std::this_thread::sleep_for(20ms);
    done = true;
  });
  EXPECT_TRUE(obms_test::eventually([&] { return done.load(); }));
  t.join();
}

TEST(Eventually, IsFalseWhenTheConditionNeverHoldsAndChecksAtLeastOnce) {
  int checks = 0;
  EXPECT_FALSE(obms_test::eventually([&] { return ++checks < 0; }, 20ms));
  EXPECT_GE(checks, 1);  // at least the last check, after the timeout
  checks = 0;
  EXPECT_TRUE(obms_test::eventually([&] { return ++checks == 1; }, 0ms));
  EXPECT_EQ(checks, 1);
}

TEST(AllocCounter, CountsOperatorNewOnThisThreadOnly) {
  obms_test::AllocCounter counter;
  EXPECT_EQ(counter.allocations(), 0u);
  auto one = std::make_unique<int>(1);
  auto many = std::make_unique<int[]>(16);
  EXPECT_EQ(counter.allocations(), 2u);
  counter.reset();
  EXPECT_EQ(counter.allocations(), 0u);
  std::thread t([] { auto elsewhere = std::make_unique<std::string>(100, 'x'); });
  t.join();
  // std::thread allocates its state on this thread; the other thread's new is not counted.
  const std::size_t with_thread = counter.allocations();
  EXPECT_LE(with_thread, 1u);
  struct alignas(64) Wide {
    char c[64];
  };
  auto wide = std::make_unique<Wide>();
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(wide.get()) % 64, 0u);
  EXPECT_EQ(counter.allocations(), with_thread + 1);
}

}  // namespace
