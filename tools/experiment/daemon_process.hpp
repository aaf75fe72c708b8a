#pragma once
// The real obms daemon as a child process: started with a command line,
// its console output written to a log file, its TCP port read from the
// "obms serving on HOST:PORT" line it logs once it serves. The destructor
// sends SIGTERM (obms zeroes the wheels and flushes the store), waits, and
// kills it only if it does not stop. The child also gets SIGTERM if this
// process dies first (PR_SET_PDEATHSIG).

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <sys/types.h>
#include <vector>

#include "common/result.hpp"

namespace experiment {

class DaemonProcess {
 public:
  /// Starts `binary args...`, stdout and stderr appended to `log_path`, and
  /// waits up to `timeout` for it to serve. Errors: "spawn" (cannot start),
  /// "daemon_exited" (it stopped; the message quotes its last log lines),
  /// "timeout".
  static common::Result<std::unique_ptr<DaemonProcess>> start(const std::string& binary,
                                                              const std::vector<std::string>& args,
                                                              const std::string& log_path,
                                                              std::chrono::milliseconds timeout);
  ~DaemonProcess();
  DaemonProcess(const DaemonProcess&) = delete;
  DaemonProcess& operator=(const DaemonProcess&) = delete;
  DaemonProcess(DaemonProcess&&) = delete;
  DaemonProcess& operator=(DaemonProcess&&) = delete;

  /// The port it serves on.
  [[nodiscard]] std::uint16_t port() const noexcept { return port_; }
  /// Its process id.
  [[nodiscard]] pid_t pid() const noexcept { return pid_; }
  /// SIGTERM, then waits up to `grace` (SIGKILL after); returns the exit
  /// status (128 + signal when killed). Idempotent.
  int stop(std::chrono::milliseconds grace = std::chrono::milliseconds(5000));

 private:
  DaemonProcess(pid_t pid, std::string log_path) : pid_(pid), log_path_(std::move(log_path)) {}
  pid_t pid_;
  std::string log_path_;
  std::uint16_t port_ = 0;
  int exit_status_ = -1;
};

/// The last `lines` lines of a text file ("" when unreadable).
[[nodiscard]] std::string tail_of_file(const std::string& path, std::size_t lines);

}  // namespace experiment
