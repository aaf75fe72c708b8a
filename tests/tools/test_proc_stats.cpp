// tools/campaign/proc_stats: what the campaigns and benchmarks read of obms
// from /proc, checked on this process (real /proc files, no copies).

#include <gtest/gtest.h>
#include <sys/prctl.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <ctime>
#include <cstring>
#include <string>
#include <vector>

#include "tools/campaign/proc_stats.hpp"

namespace {

std::string own_thread_stat() { return "/proc/self/task/" + std::to_string(::syscall(SYS_gettid)) + "/stat"; }

// This thread's CPU time [s] from the kernel's own clock.
double thread_clock_s() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// Spins until this thread has used `seconds` of CPU: the same amount of work
// however loaded the machine is.
void burn_cpu(double seconds) {
  const double end = thread_clock_s() + seconds;
  volatile unsigned long x = 0;
  while (thread_clock_s() < end) x = x + 1;
}

TEST(ProcStats, CpuSecondsAgreesWithTheThreadCpuClock) {
  const double before = campaign::cpu_seconds(own_thread_stat());
  const double clock_before = thread_clock_s();
  ASSERT_GE(before, 0.0);
  burn_cpu(0.2);
  const double after = campaign::cpu_seconds(own_thread_stat());
  const double clock_used = thread_clock_s() - clock_before;
  // /proc counts in clock ticks (10 ms at USER_HZ 100): one tick each end.
  EXPECT_NEAR(after - before, clock_used, 0.025);
}

TEST(ProcStats, CpuSecondsReadsPastACommandNameWithParenthesesAndSpaces) {
  // Field 2 of a stat file is the command name in parentheses; a name that
  // holds ") (" must not shift utime and stime.
  char old_name[32] = {};
  ::prctl(PR_GET_NAME, old_name);
  ASSERT_EQ(::prctl(PR_SET_NAME, "a) 1 2 (b"), 0);
  burn_cpu(0.05);
  const double cpu = campaign::cpu_seconds(own_thread_stat());
  const double clock = thread_clock_s();
  ::prctl(PR_SET_NAME, old_name);
  // A shifted field would read another number (a pid, a page fault count).
  EXPECT_NEAR(cpu, clock, 0.025);
}

TEST(ProcStats, UnreadableFilesGiveMinusOne) {
  EXPECT_EQ(campaign::cpu_seconds("/proc/does-not-exist/stat"), -1.0);
  EXPECT_EQ(campaign::resident_kb(-1), -1);
}

TEST(ProcStats, ResidentKbFollowsTouchedMemory) {
  const long before = campaign::resident_kb(0);
  ASSERT_GT(before, 0);
  EXPECT_EQ(campaign::resident_kb(::getpid()) > 0, true);
  std::vector<char> block(64u << 20);
  std::memset(block.data(), 1, block.size());  // resident only once touched
  const long after = campaign::resident_kb(0);
  EXPECT_GE(after - before, 60L * 1024) << "64 MiB touched";
  EXPECT_EQ(block[block.size() / 2], 1);
}

}  // namespace
