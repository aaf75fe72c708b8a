#include "common/clock.hpp"

#include <thread>

namespace common {

SteadyClock::SteadyClock() noexcept : epoch_(std::chrono::steady_clock::now()) {}

Duration SteadyClock::now() const noexcept {
  return std::chrono::duration_cast<Duration>(std::chrono::steady_clock::now() - epoch_);
}

void SteadyClock::sleep_until(Duration t) noexcept { std::this_thread::sleep_until(epoch_ + t); }

Duration SimClock::now() const noexcept {
  std::lock_guard lock(mutex_);
  return now_;
}

void SimClock::sleep_until(Duration t) noexcept {
  std::lock_guard lock(mutex_);
  if (t > now_) now_ = t;
}

void SimClock::advance(Duration d) noexcept {
  std::lock_guard lock(mutex_);
  if (d > Duration::zero()) now_ += d;
}

}  // namespace common
