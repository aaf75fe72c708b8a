#pragma once
// systemd integration (etc/systemd/obms.service, Type=notify): READY=1 once
// serving, WATCHDOG=1 from the control loop, STATUS= with the mode,
// STOPPING=1 at shutdown. Without NOTIFY_SOCKET every call does nothing.

#include <atomic>
#include <chrono>
#include <string_view>

namespace obms {

class SystemdNotifier {
 public:
  /// Reads WATCHDOG_USEC (keeps NOTIFY_SOCKET for later calls). A
  /// configured interval [s] > 0 overrides half the watchdog timeout.
  explicit SystemdNotifier(double interval_s = 0.0);
  /// READY=1 and a STATUS line.
  void ready(std::string_view status);
  /// STATUS=...
  void status(std::string_view status);
  /// WATCHDOG=1, at most once per interval (cheap to call every tick).
  void heartbeat();
  /// STOPPING=1.
  void stopping();
  /// True when a notify socket is set.
  [[nodiscard]] bool enabled() const noexcept { return enabled_; }

 private:
  bool enabled_ = false;
  std::chrono::steady_clock::duration interval_{};
  std::atomic<std::chrono::steady_clock::rep> last_beat_{0};
};

}  // namespace obms
