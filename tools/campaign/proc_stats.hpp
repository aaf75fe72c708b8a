#pragma once
// What /proc says of a process or thread: CPU time and resident memory.
// Shared by the campaigns and the benchmarks that watch obms's cost.

#include <string>
#include <sys/types.h>

namespace campaign {

/// utime + stime [s] from a /proc stat file ("/proc/PID/stat" for a whole
/// process, "/proc/self/task/TID/stat" for one thread); -1 when unreadable.
[[nodiscard]] double cpu_seconds(const std::string& stat_path);
/// Resident set size of process `pid` [kB] (/proc/PID/statm); -1 when unreadable.
[[nodiscard]] long resident_kb(pid_t pid);

}  // namespace campaign
