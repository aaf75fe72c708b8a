#include "obms/net/watcher_feed.hpp"

#include <algorithm>
#include <utility>

namespace obms {

WatcherFeed::WatcherFeed(Post post, std::vector<Sink> sinks, std::size_t max_ticks, std::size_t max_events)
    : post_(std::move(post)),
      sinks_(std::move(sinks)),
      max_ticks_(std::max<std::size_t>(1, max_ticks)),
      max_events_(std::max<std::size_t>(1, max_events)) {}

void WatcherFeed::tick(const proto::Telemetry& t) { push(Item(std::in_place_index<0>, t)); }

void WatcherFeed::event(const proto::Json& e) { push(Item(std::in_place_index<1>, e)); }

void WatcherFeed::push(Item item) {
  const bool is_tick = item.index() == 0;
  bool post = false;
  {
    std::lock_guard lock(mutex_);
    std::size_t& count = is_tick ? ticks_ : events_;
    if (count >= (is_tick ? max_ticks_ : max_events_)) {
      // The oldest of its kind goes: the watchers are behind, and what they
      // show should be the newest state.
      const auto oldest = std::find_if(inbox_.begin(), inbox_.end(),
                                       [is_tick](const Item& i) { return (i.index() == 0) == is_tick; });
      if (oldest != inbox_.end()) {
        inbox_.erase(oldest);
        --count;
        ++(is_tick ? dropped_ticks_ : dropped_events_);
      }
    }
    inbox_.push_back(std::move(item));
    ++count;
    if (!drain_posted_) {
      drain_posted_ = true;
      post = true;
    }
  }
  if (post) post_([this] { drain(); });
}

void WatcherFeed::drain() {
  std::deque<Item> items;
  {
    std::lock_guard lock(mutex_);
    items.swap(inbox_);
    ticks_ = 0;
    events_ = 0;
    drain_posted_ = false;  // what arrives from now on posts a new drain
  }
  for (const Item& item : items) {
    for (const Sink& s : sinks_) {
      if (item.index() == 0) {
        if (s.tick) s.tick(std::get<0>(item));
      } else if (s.event) {
        s.event(std::get<1>(item));
      }
    }
  }
}

std::uint64_t WatcherFeed::dropped_ticks() const {
  std::lock_guard lock(mutex_);
  return dropped_ticks_;
}

std::uint64_t WatcherFeed::dropped_events() const {
  std::lock_guard lock(mutex_);
  return dropped_events_;
}

}  // namespace obms
