#pragma once
// The two pieces every watcher's path needs (TCP sessions, the Foxglove
// bridge, the MQTT publisher): a rate decimator that picks which ticks a
// consumer gets, and a send queue that keeps what must arrive and loses the
// oldest of what may be lost, so a slow consumer never holds the robot's
// data back or grows without bound. Header-only and free of Asio, so any of
// them can use it and tests need no sockets.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <utility>

namespace obms {

/// Lets through the ticks of a `rate_hz` stream out of a loop ticking every
/// `tick_period_s`. Half a tick of slack: ticks jitter, and 5 Hz of a 20 Hz
/// loop must be every 4th tick, not every 5th.
class RateDecimator {
 public:
  RateDecimator() = default;
  RateDecimator(double rate_hz, double tick_period_s) noexcept : rate_hz_(rate_hz), tick_period_s_(tick_period_s) {}

  /// A new rate; the next tick is due at once. 0 = none.
  void set_rate(double rate_hz) noexcept {
    rate_hz_ = rate_hz;
    last_t_s_ = kNever;
  }
  [[nodiscard]] double rate_hz() const noexcept { return rate_hz_; }
  /// Whether the tick at control time `t_s` [s] goes out; when it does, it
  /// is remembered as the last one sent.
  [[nodiscard]] bool take(double t_s) noexcept {
    if (rate_hz_ <= 0.0) return false;
    if (t_s - last_t_s_ < 1.0 / rate_hz_ - 0.5 * tick_period_s_) return false;
    last_t_s_ = t_s;
    return true;
  }
  /// Marks `t_s` as sent whatever the rate (a lock-stepping client gets every tick).
  void mark(double t_s) noexcept { last_t_s_ = t_s; }

 private:
  static constexpr double kNever = -1e300;
  double rate_hz_ = 0.0;
  double tick_period_s_ = 0.0;
  double last_t_s_ = kNever;
};

/// A send queue of items, each either droppable (data: telemetry, a tick's
/// messages) or not (replies, errors, events). At most `max_droppable`
/// droppable items wait besides the one in flight; one more makes the oldest waiting droppable item
/// go (counted in dropped()). The front item may be in flight (being
/// written): it is never dropped, since part of it may be on the wire.
template <typename T>
class DropOldestQueue {
 public:
  explicit DropOldestQueue(std::size_t max_droppable) noexcept : max_droppable_(max_droppable) {}

  /// Queues `item`. Returns false when a droppable item had to go for it.
  bool push(T item, bool droppable) {
    bool full = false;
    if (droppable) {
      const std::size_t not_in_flight =
          droppable_waiting_ - (in_flight_ && !items_.empty() && items_.front().droppable ? 1 : 0);
      if (not_in_flight >= max_droppable_) {
        full = true;
        drop_oldest_droppable();
      }
      ++droppable_waiting_;
    } else {
      ++kept_waiting_;
    }
    items_.push_back(Entry{std::move(item), droppable});
    return !full;
  }
  [[nodiscard]] bool empty() const noexcept { return items_.empty(); }
  [[nodiscard]] std::size_t size() const noexcept { return items_.size(); }
  /// Items that are not droppable and not yet written (in flight included).
  [[nodiscard]] std::size_t kept() const noexcept { return kept_waiting_; }
  /// Droppable items lost so far.
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  /// The item to write next; marks it in flight.
  [[nodiscard]] const T& start_front() noexcept {
    in_flight_ = true;
    return items_.front().item;
  }
  [[nodiscard]] bool in_flight() const noexcept { return in_flight_; }
  [[nodiscard]] bool front_droppable() const noexcept { return items_.front().droppable; }
  /// The front item was written.
  void pop_front() noexcept {
    (items_.front().droppable ? droppable_waiting_ : kept_waiting_) -= 1;
    items_.pop_front();
    in_flight_ = false;
  }
  /// Everything but the item in flight goes (a client dropped for not reading).
  void clear_waiting() noexcept {
    const std::size_t keep = in_flight_ && !items_.empty() ? 1 : 0;
    items_.erase(items_.begin() + static_cast<std::ptrdiff_t>(keep), items_.end());
    droppable_waiting_ = keep == 1 && items_.front().droppable ? 1 : 0;
    kept_waiting_ = keep == 1 && !items_.front().droppable ? 1 : 0;
  }
  void clear() noexcept {
    items_.clear();
    droppable_waiting_ = kept_waiting_ = 0;
    in_flight_ = false;
  }

 private:
  struct Entry {
    T item;
    bool droppable;
  };
  void drop_oldest_droppable() {
    for (auto it = items_.begin() + (in_flight_ ? 1 : 0); it != items_.end(); ++it) {
      if (it->droppable) {
        items_.erase(it);
        --droppable_waiting_;
        ++dropped_;
        return;
      }
    }
  }

  std::size_t max_droppable_;
  std::deque<Entry> items_;
  std::size_t droppable_waiting_ = 0;  // the in-flight one included
  std::size_t kept_waiting_ = 0;
  std::uint64_t dropped_ = 0;
  bool in_flight_ = false;
};

}  // namespace obms
