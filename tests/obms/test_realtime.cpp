// The control thread's real-time setup (obms/realtime.hpp, issue 15) through
// its system-call seam: what is in force and what is said when a privilege
// is missing. Nothing here changes this process's scheduling.
#include <gtest/gtest.h>

#include <cerrno>
#include <string>
#include <vector>

#include "obms/realtime.hpp"

namespace obms {
namespace {

// Records the calls made; each returns the errno value it was given.
struct FakeCalls {
  int fifo_result = 0;
  int lock_result = 0;
  int affinity_result = 0;
  std::vector<std::string> calls;

  RealtimeCalls calls_for_test() {
    RealtimeCalls c;
    c.set_fifo = [this](int p) {
      calls.push_back("fifo " + std::to_string(p));
      return fifo_result;
    };
    c.lock_memory = [this] {
      calls.push_back("mlockall");
      return lock_result;
    };
    c.set_affinity = [this](const std::vector<int>& cpus) {
      std::string s = "affinity";
      for (const int cpu : cpus) s += " " + std::to_string(cpu);
      calls.push_back(s);
      return affinity_result;
    };
    return c;
  }
};

ControlConfig all_on() {
  ControlConfig c;
  c.realtime_priority = 80;
  c.lock_memory = true;
  c.cpu_affinity = {1};
  return c;
}

TEST(Realtime, NothingAskedNothingCalled) {
  FakeCalls f;
  const RealtimeState s = apply_realtime(ControlConfig{}, f.calls_for_test());
  EXPECT_TRUE(f.calls.empty());
  EXPECT_EQ(s.priority, 0);
  EXPECT_FALSE(s.memory_locked);
  EXPECT_TRUE(s.cpus.empty());
  EXPECT_TRUE(s.warnings.empty());
}

TEST(Realtime, EverythingGrantedIsInForceWithoutWarnings) {
  FakeCalls f;
  const RealtimeState s = apply_realtime(all_on(), f.calls_for_test());
  // Memory is locked before the thread goes real-time (page faults at FIFO
  // priority would hold the core).
  EXPECT_EQ(f.calls, (std::vector<std::string>{"mlockall", "affinity 1", "fifo 80"}));
  EXPECT_EQ(s.priority, 80);
  EXPECT_TRUE(s.memory_locked);
  EXPECT_EQ(s.cpus, std::vector<int>{1});
  EXPECT_TRUE(s.warnings.empty());
}

// The unprivileged case (no LimitRTPRIO): one warning naming the key, the
// failure and how to grant it; the rest still applies.
TEST(Realtime, FifoRefusedWithEpermWarnsOnceAndRunsAtNormalPriority) {
  FakeCalls f;
  f.fifo_result = EPERM;
  const RealtimeState s = apply_realtime(all_on(), f.calls_for_test());
  EXPECT_EQ(s.priority, 0);
  EXPECT_TRUE(s.memory_locked);
  EXPECT_EQ(s.cpus, std::vector<int>{1});
  ASSERT_EQ(s.warnings.size(), 1u);
  const std::string& w = s.warnings[0];
  EXPECT_EQ(w.rfind("control.realtime_priority = 80: SCHED_FIFO for the control thread failed: ", 0), 0u) << w;
  EXPECT_NE(w.find("(EPERM)"), std::string::npos) << w;
  EXPECT_NE(w.find("running at normal priority"), std::string::npos) << w;
  EXPECT_NE(w.find("LimitRTPRIO=80"), std::string::npos) << w;
  EXPECT_NE(w.find("CAP_SYS_NICE"), std::string::npos) << w;
}

TEST(Realtime, MlockallRefusedWarnsHowToGrantItAndTheRestApplies) {
  FakeCalls f;
  f.lock_result = EPERM;
  const RealtimeState s = apply_realtime(all_on(), f.calls_for_test());
  EXPECT_FALSE(s.memory_locked);
  EXPECT_EQ(s.priority, 80);
  ASSERT_EQ(s.warnings.size(), 1u);
  EXPECT_EQ(s.warnings[0].rfind("control.lock_memory = true: mlockall(MCL_CURRENT | MCL_FUTURE) failed: ", 0), 0u)
      << s.warnings[0];
  EXPECT_NE(s.warnings[0].find("LimitMEMLOCK=infinity"), std::string::npos) << s.warnings[0];
}

TEST(Realtime, EveryFailureGetsItsOwnWarning) {
  FakeCalls f;
  f.fifo_result = EPERM;
  f.lock_result = ENOMEM;  // RLIMIT_MEMLOCK too small for an unprivileged user
  f.affinity_result = EINVAL;
  const RealtimeState s = apply_realtime(all_on(), f.calls_for_test());
  EXPECT_EQ(s.priority, 0);
  EXPECT_FALSE(s.memory_locked);
  EXPECT_TRUE(s.cpus.empty());
  ASSERT_EQ(s.warnings.size(), 3u);
  EXPECT_NE(s.warnings[0].find("(ENOMEM)"), std::string::npos) << s.warnings[0];
  EXPECT_EQ(s.warnings[1].rfind("control.cpu_affinity = [1]: pinning the control thread failed: ", 0), 0u)
      << s.warnings[1];
  EXPECT_NE(s.warnings[1].find("(EINVAL)"), std::string::npos) << s.warnings[1];
  EXPECT_NE(s.warnings[2].find("(EPERM)"), std::string::npos) << s.warnings[2];
}

// Issue 33: the io thread's SCHED_FIFO through the same seam.
TEST(Realtime, IoThreadFifoIsAppliedOnlyWhenAskedAndWarnsWhenRefused) {
  FakeCalls none;
  const IoRealtimeState off = apply_io_realtime(0, none.calls_for_test());
  EXPECT_TRUE(none.calls.empty());
  EXPECT_EQ(off.priority, 0);
  EXPECT_TRUE(off.warning.empty());

  FakeCalls granted;
  const IoRealtimeState on = apply_io_realtime(40, granted.calls_for_test());
  EXPECT_EQ(granted.calls, std::vector<std::string>{"fifo 40"});
  EXPECT_EQ(on.priority, 40);
  EXPECT_TRUE(on.warning.empty());

  FakeCalls refused;
  refused.fifo_result = EPERM;
  const IoRealtimeState r = apply_io_realtime(40, refused.calls_for_test());
  EXPECT_EQ(r.priority, 0);
  EXPECT_EQ(r.warning.rfind("control.io_realtime_priority = 40: SCHED_FIFO for the io thread failed: ", 0), 0u)
      << r.warning;
  EXPECT_NE(r.warning.find("(EPERM)"), std::string::npos) << r.warning;
  EXPECT_NE(r.warning.find("LimitRTPRIO=40"), std::string::npos) << r.warning;
}

TEST(Realtime, ACpuTheProcessCannotUseIsAConfigError) {
  EXPECT_TRUE(check_cpu_affinity({}, {0, 1}, "obms.toml"));
  EXPECT_TRUE(check_cpu_affinity({1, 0}, {0, 1}, "obms.toml"));
  auto r = check_cpu_affinity({0, 3}, {0, 1}, "obms.toml");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "bad_config");
  EXPECT_EQ(r.error().message, "obms.toml: control.cpu_affinity: CPU 3 is not available to obms (available: 0, 1)");
}

// The process runs on at least one CPU, and whatever this machine allows
// passes the start-up check.
TEST(Realtime, AllowedCpusAreThoseTheProcessMayRunOn) {
  const std::vector<int> cpus = allowed_cpus();
  ASSERT_FALSE(cpus.empty());
  EXPECT_TRUE(check_cpu_affinity(cpus, cpus, "obms.toml"));
}

}  // namespace
}  // namespace obms
