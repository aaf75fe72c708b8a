#pragma once
// The control thread's optional real-time setup ([control] realtime_priority,
// lock_memory, cpu_affinity; issue 15). On a busy onboard PC (a camera
// driver, a planner) the normal scheduler lets the control thread wait
// behind other runnable threads for milliseconds; SCHED_FIFO runs it as soon
// as its deadline comes, mlockall keeps its pages resident, and an affinity
// keeps it on a core of its own choosing.
//
// A privilege that is missing (EPERM from an unprivileged user without
// LimitRTPRIO/LimitMEMLOCK, a container without CAP_SYS_NICE) is never a
// start-up failure: each item that fails gives one warning naming what failed
// and how to grant it, and the loop runs without it. The system calls are a
// seam (RealtimeCalls) so that those paths are tested without the privilege
// missing for real.

#include <functional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "obms/config.hpp"

namespace obms {

/// The system calls of the real-time setup; each returns 0 or an errno value.
struct RealtimeCalls {
  /// SCHED_FIFO at `priority` for the calling thread.
  std::function<int(int priority)> set_fifo;
  /// mlockall(MCL_CURRENT | MCL_FUTURE) for the process.
  std::function<int()> lock_memory;
  /// Pins the calling thread to `cpus`.
  std::function<int(const std::vector<int>& cpus)> set_affinity;

  /// The real ones (pthread_setschedparam, mlockall, pthread_setaffinity_np).
  [[nodiscard]] static RealtimeCalls system();
};

/// What is in force after apply_realtime (status.loop.realtime).
struct RealtimeState {
  int priority = 0;           ///< SCHED_FIFO priority of the control thread; 0 = normal scheduling
  bool memory_locked = false;  ///< mlockall succeeded
  std::vector<int> cpus;      ///< CPUs the control thread is pinned to; empty = any
  std::vector<std::string> warnings;  ///< one per item asked for that failed (logged by the caller)
};

/// Applies what `control` asks for to the calling thread (and the process,
/// for lock_memory) through `calls`. Never fails: an item whose call fails
/// is left out of the state and named in a warning.
[[nodiscard]] RealtimeState apply_realtime(const ControlConfig& control, const RealtimeCalls& calls);

/// The io thread's SCHED_FIFO ([control] io_realtime_priority): what is in
/// force (status.loop.realtime.io_priority) and, when refused, the warning.
struct IoRealtimeState {
  int priority = 0;      ///< 0 = normal scheduling
  std::string warning;  ///< empty unless asked for and refused
};

/// SCHED_FIFO at `priority` for the calling thread, the io thread (nothing
/// asked for at 0). Never fails, like apply_realtime. Threads the io thread
/// starts afterwards would inherit the policy, so the daemon calls it after
/// every other thread has been started (Daemon::run).
[[nodiscard]] IoRealtimeState apply_io_realtime(int priority, const RealtimeCalls& calls);

/// The CPUs this process may run on (sched_getaffinity), ascending.
[[nodiscard]] std::vector<int> allowed_cpus();

/// Start-up check of [control] cpu_affinity against `allowed` (the CPUs this
/// process may run on): a CPU that is not there is a configuration error
/// ("bad_config", naming `source`, the key and the CPUs available), not a
/// missing privilege, because pinning to the others only would silently run
/// the loop somewhere it was not meant to.
[[nodiscard]] common::Result<void> check_cpu_affinity(const std::vector<int>& cpus, const std::vector<int>& allowed,
                                                      std::string_view source);

}  // namespace obms
