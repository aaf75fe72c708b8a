#include "obms/notify.hpp"

#include <systemd/sd-daemon.h>

#include <cstdlib>
#include <string>

namespace obms {

SystemdNotifier::SystemdNotifier(double interval_s) {
  enabled_ = std::getenv("NOTIFY_SOCKET") != nullptr;
  std::uint64_t usec = 0;
  if (interval_s > 0.0) {
    interval_ = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(interval_s));
  } else if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
    interval_ = std::chrono::microseconds(usec / 2);
  } else {
    interval_ = std::chrono::seconds(1);
  }
}

void SystemdNotifier::ready(std::string_view s) {
  if (!enabled_) return;
  const std::string msg = "READY=1\nSTATUS=" + std::string(s);
  sd_notify(0, msg.c_str());
}

void SystemdNotifier::status(std::string_view s) {
  if (!enabled_) return;
  const std::string msg = "STATUS=" + std::string(s);
  sd_notify(0, msg.c_str());
}

void SystemdNotifier::heartbeat() {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
  const auto last = last_beat_.load();
  if (now - last < interval_.count()) return;
  last_beat_.store(now);
  sd_notify(0, "WATCHDOG=1");
}

void SystemdNotifier::stopping() {
  if (!enabled_) return;
  sd_notify(0, "STOPPING=1\nSTATUS=stopping");
}

}  // namespace obms
