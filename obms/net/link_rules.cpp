// The link rules of issue 15 on the io thread: drives stamped with sent_ms
// that spent too long on the link are refused (PROTOCOL.md section 6,
// obms/control/transit_delay.hpp), and a lease holder silent for too long
// loses the lease (section 4, obms/control/holder_liveness.hpp).

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>

#include "obms/control/holder_liveness.hpp"
#include "obms/net/server.hpp"
#include "obms/net/session.hpp"
#include "proto/messages.hpp"

namespace obms {

bool Server::accept_transit(const std::shared_ptr<Session>& s, const proto::Message& m) {
  if (!proto::has(m.body, "sent_ms")) return true;  // optional: older clients do not stamp
  auto sent_ms = proto::get_number(m.body, "sent_ms", 0.0, static_cast<double>(proto::kMaxJsonInteger), m.type);
  if (!sent_ms) {
    s->send_json(proto::make_error(m.id, sent_ms.error().code, sent_ms.error().message));
    return false;
  }
  // Every stamped message teaches the offset, late ones included (a ping
  // keeps the baseline fresh while the operator does not drive).
  const double late_s = s->transit_.observe(*sent_ms, s->heard_at_);
  const double max_s = config_.control.max_command_age_s;
  if (m.type != "drive" || max_s <= 0.0 || late_s <= max_s) return true;
  board_.latest(snap_);
  // The loop waits for a lock-stepping client's step, so its commands apply
  // at the tick it meant however long they were on the way.
  if (snap_.lockstep_client == s->id_) return true;
  char what[160];
  std::snprintf(what, sizeof what,
                "drive.sent_ms: this command was %.3f s longer on the link than the fastest recent one "
                "(limit [control] max_command_age_s = %.3f s): dropped",
                late_s, max_s);
  spdlog::debug("client {}: late drive ({:.3f} s): dropped", s->id_, late_s);
  s->send_json(proto::make_error(m.id, proto::code::late_command, what));
  return false;
}

void Server::watch_holder() {
  const HolderLiveness liveness(config_.control.holder_silence_timeout_s);
  const auto it = holder_ == 0 ? sessions_.end() : sessions_.find(holder_);
  if (!liveness.enabled() || it == sessions_.end()) {
    holder_timer_.cancel();
    return;
  }
  const common::Duration wait = liveness.silent_at(it->second->heard_at_) - link_clock_.now();
  holder_timer_.expires_after(std::max(wait, common::Duration::zero()));  // cancels the previous wait
  holder_timer_.async_wait([this, watched = holder_](const boost::system::error_code& ec) {
    if (!ec) check_holder(watched);
  });
}

void Server::check_holder(std::uint64_t watched) {
  if (holder_ != watched || shutting_down_) return;
  const auto it = sessions_.find(holder_);
  if (it == sessions_.end()) return;
  Session& s = *it->second;
  // Bytes already in the socket buffer were heard, even if their read has
  // not run yet (a busy io thread must not cost an operator the lease).
  boost::system::error_code ec;
  if (s.socket_.available(ec) > 0 && !ec) s.heard_at_ = link_clock_.now();
  const HolderLiveness liveness(config_.control.holder_silence_timeout_s);
  if (!liveness.silent(s.heard_at_, link_clock_.now())) return watch_holder();  // heard meanwhile
  spdlog::warn("client {} ('{}', {}) holds the operator lease but sent nothing for {:.1f} s: lease released", s.id_,
               s.name_, s.peer_, config_.control.holder_silence_timeout_s);
  // Like a takeover: the holder stays connected as a monitor and is told
  // why, in case its link comes back.
  s.role_ = proto::Role::monitor;
  s.send_json(proto::to_json(proto::LeaseLostEvent{"timed_out", std::nullopt}));
  set_holder(0, "timed_out");
}

}  // namespace obms
