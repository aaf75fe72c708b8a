#pragma once
// The silent lease holder rule (PROTOCOL.md section 4, "Liveness"; issue 15).
// The deadman stops the wheels when commands stop, but the lease itself used
// to stay with a holder whose link died without a FIN (WiFi gone) until TCP
// gave up, many minutes later: no other operator could connect meanwhile.
// Whatever arrives from the holder shows that its link is alive (a client
// sends a `ping` when it has nothing else to send); a holder from which
// nothing arrived for the timeout loses the lease.
//
// Pure: the caller passes times of its link clock (real time: obms/net
// measures a network's silence in real time, even when the control clock is
// simulated), so unit tests need no clock.

#include "common/clock.hpp"

namespace obms {

class HolderLiveness {
 public:
  /// `timeout_s` [s]; 0 = a silent holder keeps the lease (the old rule).
  explicit HolderLiveness(double timeout_s) noexcept
      : timeout_(timeout_s > 0.0 ? common::from_seconds(timeout_s) : common::Duration::zero()) {}

  /// False when the rule is off.
  [[nodiscard]] bool enabled() const noexcept { return timeout_ > common::Duration::zero(); }
  /// [link clock] when a holder last heard from at `last_heard` becomes silent.
  [[nodiscard]] common::Duration silent_at(common::Duration last_heard) const noexcept { return last_heard + timeout_; }
  /// True when a holder last heard from at `last_heard` has been silent too long at `now`.
  [[nodiscard]] bool silent(common::Duration last_heard, common::Duration now) const noexcept {
    return enabled() && now >= silent_at(last_heard);
  }

 private:
  common::Duration timeout_;
};

}  // namespace obms
