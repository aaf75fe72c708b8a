#include "obms/control/transit_delay.hpp"

#include <algorithm>

namespace obms {

double TransitDelay::observe(double sent_ms, common::Duration received) noexcept {
  const double received_ms = common::to_seconds(received) * 1000.0;
  const double offset_ms = received_ms - sent_ms;
  if (!seen_) {
    seen_ = true;
    baseline_ms_ = offset_ms;
  } else {
    const double elapsed_ms = std::max(0.0, received_ms - last_received_ms_);
    baseline_ms_ = std::min(offset_ms, baseline_ms_ + kBaselineRise * elapsed_ms);
  }
  last_received_ms_ = received_ms;
  return std::max(0.0, offset_ms - baseline_ms_) / 1000.0;
}

}  // namespace obms
