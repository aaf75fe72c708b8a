#pragma once
// The room of TCP sessions (io thread only): it owns every Session, numbers
// them, counts them by role, fans lines out to the welcomed ones, and keeps
// connections that have not finished their handshake from crowding out the
// ones that have (issue 27): at most [server] max_unauthenticated of them in
// all and max_unauthenticated_per_address from one address. A new
// connection beyond a cap closes the oldest unfinished one of the address
// that has the most, so a flood costs its sender its own connections and an
// operator who connects meanwhile, and answers within the handshake, gets in.

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "obms/config.hpp"
#include "obms/net/session.hpp"

namespace obms {

/// A connection that has not finished its handshake, oldest first.
struct PendingConnection {
  std::uint64_t id = 0;
  std::string_view address;
};

/// Which unfinished connection to close so that one more from
/// `new_address` fits the caps; none when it fits as it is. Pure.
[[nodiscard]] std::optional<std::uint64_t> choose_eviction(std::span<const PendingConnection> pending,
                                                           std::string_view new_address, std::size_t max_total,
                                                           std::size_t max_per_address);

class SessionManager {
 public:
  explicit SessionManager(const ServerConfig& config) : config_(config) {}

  /// Makes room for a connection from its address (closing the unfinished
  /// connection choose_eviction() names, also when the room is full of
  /// them), then creates its session. `full`: every slot is taken by
  /// welcomed or closing clients (the caller refuses it: too_many_clients).
  struct Admitted {
    std::shared_ptr<Session> session;
    bool full = false;
  };
  [[nodiscard]] Admitted admit(SessionHost& host, Session::tcp::socket socket, double tick_period_s);
  /// Closes the oldest unfinished connection at least `min_age` old, if any
  /// (to free a file descriptor when accept() runs out of them, or a slot
  /// when the room is full); true when one was closed.
  bool evict_oldest_unauthenticated(std::chrono::steady_clock::duration min_age = {});
  /// A client id no session will have (for an operator that is not a TCP
  /// session: the ROS 2 /cmd_vel source).
  [[nodiscard]] std::uint64_t reserve_id() noexcept { return next_id_++; }
  /// Forgets `id`; the session (kept alive for the caller), or null.
  std::shared_ptr<Session> remove(std::uint64_t id);

  [[nodiscard]] std::shared_ptr<Session> find(std::uint64_t id) const;
  [[nodiscard]] std::size_t size() const noexcept { return sessions_.size(); }
  [[nodiscard]] bool empty() const noexcept { return sessions_.empty(); }
  /// Unfinished handshakes now.
  [[nodiscard]] std::size_t unauthenticated() const noexcept;
  /// Welcomed clients by role.
  struct Counts {
    std::size_t control = 0;
    std::size_t monitor = 0;
  };
  [[nodiscard]] Counts counts() const noexcept;
  /// Connections closed to make room (status.clients.evicted).
  [[nodiscard]] std::uint64_t evicted() const noexcept { return evicted_; }

  /// One line to every welcomed client (an event, never dropped).
  void broadcast(const std::shared_ptr<const std::string>& line);
  /// Calls `f` for every session (ids ascending). `f` must not add or remove sessions.
  void for_each(const std::function<void(Session&)>& f);
  /// Every session, for closing them all (copies: closing may remove).
  [[nodiscard]] std::vector<std::shared_ptr<Session>> all() const;

 private:
  void evict(std::uint64_t id, const char* why);
  /// The connections that have not finished their handshake and are at
  /// least `min_age` old, oldest first (ids ascend with age).
  [[nodiscard]] std::vector<PendingConnection> unfinished(std::chrono::steady_clock::duration min_age) const;

  const ServerConfig& config_;
  std::map<std::uint64_t, std::shared_ptr<Session>> sessions_;
  std::uint64_t next_id_ = 1;
  std::uint64_t evicted_ = 0;
  std::uint64_t evictions_logged_ = 0;
  std::chrono::steady_clock::time_point last_eviction_log_{};
};

}  // namespace obms
