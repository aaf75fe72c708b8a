#include "obms/realtime.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace obms {

namespace {

std::string join(const std::vector<int>& v) {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i == 0 ? "" : ", ") + std::to_string(v[i]);
  return s;
}

// "Operation not permitted (EPERM)": the text and the name users search for.
std::string describe(int err) {
  const char* name = err == EPERM ? "EPERM" : err == ENOMEM ? "ENOMEM" : err == EINVAL ? "EINVAL" : err == EAGAIN ? "EAGAIN" : nullptr;
  std::string s = std::strerror(err);
  if (name != nullptr) s += std::string(" (") + name + ")";
  return s;
}

// How to grant SCHED_FIFO at `prio`, for the warning when it was refused.
std::string how_to_grant_fifo(int err, const std::string& prio) {
  if (err != EPERM) return "Check that the kernel allows SCHED_FIFO at this priority";
  return "Grant it with LimitRTPRIO=" + prio +
         " (or higher) in the service (etc/systemd/obms.service), CAP_SYS_NICE, or `ulimit -r " + prio +
         "` before starting obms; in a container also --cap-add=SYS_NICE";
}

}  // namespace

RealtimeCalls RealtimeCalls::system() {
  RealtimeCalls c;
  c.set_fifo = [](int priority) {
    sched_param p{};
    p.sched_priority = priority;
    return ::pthread_setschedparam(::pthread_self(), SCHED_FIFO, &p);
  };
  c.lock_memory = [] { return ::mlockall(MCL_CURRENT | MCL_FUTURE) == 0 ? 0 : errno; };
  c.set_affinity = [](const std::vector<int>& cpus) {
    cpu_set_t set;
    CPU_ZERO(&set);
    for (const int cpu : cpus) CPU_SET(static_cast<std::size_t>(cpu), &set);
    return ::pthread_setaffinity_np(::pthread_self(), sizeof set, &set);
  };
  return c;
}

RealtimeState apply_realtime(const ControlConfig& control, const RealtimeCalls& calls) {
  RealtimeState state;
  // Memory first: with SCHED_FIFO already set, faulting every page in would
  // hold a core at real-time priority for as long as that takes.
  if (control.lock_memory) {
    if (const int err = calls.lock_memory(); err == 0) {
      state.memory_locked = true;
    } else {
      state.warnings.push_back(
          "control.lock_memory = true: mlockall(MCL_CURRENT | MCL_FUTURE) failed: " + describe(err) +
          "; running with memory that may be paged out. Grant it with LimitMEMLOCK=infinity in the service "
          "(etc/systemd/obms.service), CAP_IPC_LOCK, or `ulimit -l unlimited` before starting obms");
    }
  }
  if (!control.cpu_affinity.empty()) {
    if (const int err = calls.set_affinity(control.cpu_affinity); err == 0) {
      state.cpus = control.cpu_affinity;
    } else {
      state.warnings.push_back("control.cpu_affinity = [" + join(control.cpu_affinity) +
                               "]: pinning the control thread failed: " + describe(err) +
                               "; it runs on any CPU. The CPUs must be in the service's CPUAffinity= and the "
                               "container's cpuset, if either is set");
    }
  }
  if (control.realtime_priority > 0) {
    const std::string prio = std::to_string(control.realtime_priority);
    if (const int err = calls.set_fifo(control.realtime_priority); err == 0) {
      state.priority = control.realtime_priority;
    } else {
      state.warnings.push_back("control.realtime_priority = " + prio +
                               ": SCHED_FIFO for the control thread failed: " + describe(err) +
                               "; running at normal priority. " + how_to_grant_fifo(err, prio));
    }
  }
  return state;
}

IoRealtimeState apply_io_realtime(int priority, const RealtimeCalls& calls) {
  IoRealtimeState state;
  if (priority <= 0) return state;
  const std::string prio = std::to_string(priority);
  if (const int err = calls.set_fifo(priority); err == 0) {
    state.priority = priority;
  } else {
    state.warning = "control.io_realtime_priority = " + prio + ": SCHED_FIFO for the io thread failed: " +
                    describe(err) + "; it runs at normal priority, and a drive may wait for a core before it "
                    "reaches the control thread. " + how_to_grant_fifo(err, prio);
  }
  return state;
}

std::vector<int> allowed_cpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (::sched_getaffinity(0, sizeof set, &set) != 0) return cpus;
  for (int cpu = 0; cpu < CPU_SETSIZE; ++cpu) {
    if (CPU_ISSET(static_cast<std::size_t>(cpu), &set)) cpus.push_back(cpu);
  }
  return cpus;
}

common::Result<void> check_cpu_affinity(const std::vector<int>& cpus, const std::vector<int>& allowed,
                                        std::string_view source) {
  for (const int cpu : cpus) {
    bool found = false;
    for (const int a : allowed) found = found || a == cpu;
    if (!found) {
      return common::fail("bad_config", std::string(source) + ": control.cpu_affinity: CPU " + std::to_string(cpu) +
                                            " is not available to obms (available: " + join(allowed) + ")");
    }
  }
  return {};
}

}  // namespace obms
