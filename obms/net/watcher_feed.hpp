#pragma once
// The hand-over from the TCP server (the io thread) to the watchers: the
// Foxglove bridge and the MQTT publisher, which run on their own thread so
// that nothing a watcher does (or makes obms do) takes time from the control
// link's clients (issue 27).
//
// The io thread calls tick() and event(): each copies the item into a small
// inbox under a mutex held only for the push, and posts one drain to the
// watchers' thread when none is pending. It never waits for a watcher. The
// inbox is bounded: when the watchers fall behind, the oldest queued tick
// goes first (watchers want the newest state), then the oldest event beyond
// max_events; both are counted. Order is kept: a drain delivers ticks and
// events in the order the server produced them.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <functional>
#include <mutex>
#include <variant>
#include <vector>

#include "proto/codec.hpp"
#include "proto/messages.hpp"

namespace obms {

class WatcherFeed {
 public:
  /// Runs a function on the watchers' thread (e.g. asio::post to its io_context).
  using Post = std::function<void(std::function<void()>)>;
  /// One watcher: called on the watchers' thread, in order.
  struct Sink {
    std::function<void(const proto::Telemetry&)> tick;
    std::function<void(const proto::Json&)> event;
  };

  WatcherFeed(Post post, std::vector<Sink> sinks, std::size_t max_ticks = 4, std::size_t max_events = 4096);
  WatcherFeed(const WatcherFeed&) = delete;
  WatcherFeed& operator=(const WatcherFeed&) = delete;

  /// One tick's telemetry (any thread; never waits for a watcher).
  void tick(const proto::Telemetry& t);
  /// One protocol event (any thread; never waits for a watcher).
  void event(const proto::Json& e);

  /// Ticks and events lost because the watchers were behind.
  [[nodiscard]] std::uint64_t dropped_ticks() const;
  [[nodiscard]] std::uint64_t dropped_events() const;

 private:
  using Item = std::variant<proto::Telemetry, proto::Json>;
  void push(Item item);
  void drain();  ///< the watchers' thread

  Post post_;
  std::vector<Sink> sinks_;
  std::size_t max_ticks_;
  std::size_t max_events_;
  mutable std::mutex mutex_;  ///< guards the members below
  std::deque<Item> inbox_;
  std::size_t ticks_ = 0;
  std::size_t events_ = 0;
  bool drain_posted_ = false;
  std::uint64_t dropped_ticks_ = 0;
  std::uint64_t dropped_events_ = 0;
};

}  // namespace obms
