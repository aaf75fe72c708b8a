// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/net/session_manager.hpp"

#include <spdlog/spdlog.h>

#include <vector>

namespace obms {

std::optional<std::uint64_t> choose_eviction(std::span<const PendingConnection> pending, std::string_view new_address,
                                             std::size_t max_total, std::size_t max_per_address) {
  std::map<std::string_view, std::size_t> per_address;
  for (const auto& p : pending) ++per_address[p.address];
  const auto oldest_of = [&](std::string_view address) -> std::optional<std::uint64_t> {
    for (const auto& p : pending) {
      if (p.address == address) return p.id;
    }
    return std::nullopt;
  };
  if (max_per_address > 0 && per_address[new_address] >= max_per_address) return oldest_of(new_address);
  if (pending.size() < max_total || pending.empty()) return std::nullopt;
  // The address with the most unfinished connections pays (ties: the one
  // whose oldest connection is oldest, i.e. the first met in age order).
  std::string_view worst;
  std::size_t most = 0;
  for (const auto& p : pending) {
    if (per_address[p.address] > most) {
      most = per_address[p.address];
      worst = p.address;
    }
  }
  return oldest_of(worst);
}

std::vector<PendingConnection> SessionManager::unfinished(std::chrono::steady_clock::duration min_age) const {
  const auto now = std::chrono::steady_clock::now();
  std::vector<PendingConnection> pending;
  for (const auto& [id, s] : sessions_) {
    if (s->unauthenticated() && now - s->connected_at() >= min_age) pending.push_back({id, s->peer_address()});
  }
  return pending;
}

SessionManager::Admitted SessionManager::admit(SessionHost& host, Session::tcp::socket socket, double tick_period_s) {
  boost::system::error_code ec;
  const auto ep = socket.remote_endpoint(ec);
  const std::string address = ec ? std::string("?") : ep.address().to_string();
  const auto pending = unfinished({});
  if (auto victim = choose_eviction(pending, address, config_.max_unauthenticated,
                                    config_.max_unauthenticated_per_address)) {
    evict(*victim, "too many unfinished handshakes");
  }
  // Closing sessions still hold a slot until they are gone; a room full of
  // welcomed and closing clients refuses the newcomer.
  // Sessions already closing (one just evicted above included) are on
  // their way out and do not count, so one newcomer closes at most one.
  std::size_t live = 0;
  for (const auto& [id, s] : sessions_) live += s->phase() == Session::Phase::closing ? 0 : 1;
  const bool full = live >= config_.max_clients && !evict_oldest_unauthenticated();
  const std::uint64_t id = next_id_++;
  auto s = std::make_shared<Session>(host, config_, std::move(socket), id, tick_period_s);
  sessions_.emplace(id, s);
  return Admitted{std::move(s), full};
}

bool SessionManager::evict_oldest_unauthenticated(std::chrono::steady_clock::duration min_age) {
  const auto pending = unfinished(min_age);
  if (pending.empty()) return false;
  // Zero caps: the choice is the oldest of the address with the most.
  const auto victim = choose_eviction(pending, "", 0, 0);
  if (!victim) return false;
  evict(*victim, "no room for a new connection");
  return true;
}

void SessionManager::evict(std::uint64_t id, const char* why) {
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return;
  ++evicted_;
  // Rate-limited: a flood must not also flood the journal.
  const auto now = std::chrono::steady_clock::now();
  if (now - last_eviction_log_ >= std::chrono::seconds(10)) {
    spdlog::warn("closed unfinished connection {} ({}): {} ({} such closed in the last period, {} in all)", id,
                 it->second->peer(), why, evicted_ - evictions_logged_, evicted_);
    evictions_logged_ = evicted_;
    last_eviction_log_ = now;
  }
  // At once, without the error line or the linger: the descriptor is the
  // point, and the peer never said who it is.
  it->second->close_now();
}

std::shared_ptr<Session> SessionManager::remove(std::uint64_t id) {
  const auto it = sessions_.find(id);
  if (it == sessions_.end()) return nullptr;
  auto keep = it->second;
  sessions_.erase(it);
  return keep;
}

std::shared_ptr<Session> SessionManager::find(std::uint64_t id) const {
  const auto it = id == 0 ? sessions_.end() : sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

std::size_t SessionManager::unauthenticated() const noexcept {
  std::size_t n = 0;
  for (const auto& [id, s] : sessions_) n += s->unauthenticated() ? 1 : 0;
  return n;
}

SessionManager::Counts SessionManager::counts() const noexcept {
  Counts c;
  for (const auto& [id, s] : sessions_) {
    if (!s->ready()) continue;
    (s->role() == proto::Role::control ? c.control : c.monitor) += 1;
  }
  return c;
}

void SessionManager::broadcast(const std::shared_ptr<const std::string>& line) {
  for (auto& [id, s] : sessions_) {
    if (s->ready()) s->send(line, false);
  }
}

void SessionManager::for_each(const std::function<void(Session&)>& f) {
  for (auto& [id, s] : sessions_) f(*s);
}

std::vector<std::shared_ptr<Session>> SessionManager::all() const {
  std::vector<std::shared_ptr<Session>> v;
  v.reserve(sessions_.size());
  for (const auto& [id, s] : sessions_) v.push_back(s);
  return v;
}

}  // namespace obms
