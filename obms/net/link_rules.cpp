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

bool Server::accept_transit(Session& s, const proto::Message& m, std::optional<double> sent_ms) {
  if (!sent_ms) return true;  // optional: older clients do not stamp
  // Every stamped message teaches the offset, late ones included (a ping
  // keeps the baseline fresh while the operator does not drive).
  const double late_s = s.transit().observe(*sent_ms, s.heard_at());
  const double max_s = config_.control.max_command_age_s;
  if (m.type != "drive" || max_s <= 0.0 || late_s <= max_s) return true;
  board_.latest(snap_);
  // The loop waits for a lock-stepping client's step, so its commands apply
  // at the tick it meant however long they were on the way.
  if (snap_.lockstep_client == s.id()) return true;
  char what[160];
  std::snprintf(what, sizeof what,
                "drive.sent_ms: this command was %.3f s longer on the link than the fastest recent one "
                "(limit [control] max_command_age_s = %.3f s): dropped",
                late_s, max_s);
  spdlog::debug("client {}: late drive ({:.3f} s): dropped", s.id(), late_s);
  s.send_json(proto::make_error(m.id, proto::code::late_command, what));
  return false;
}

void Server::watch_holder() {
  const HolderLiveness liveness(config_.control.holder_silence_timeout_s);
  const bool ros2_holds = ros2_.id != 0 && lease_.held_by(ros2_.id);
  const auto holder = sessions_.find(lease_.holder());
  if (!liveness.enabled() || (!holder && !ros2_holds)) {
    holder_timer_.cancel();
    return;
  }
  const common::Duration heard = ros2_holds ? ros2_.heard_at : holder->heard_at();
  const common::Duration wait = liveness.silent_at(heard) - link_clock_.now();
  holder_timer_.expires_after(std::max(wait, common::Duration::zero()));  // cancels the previous wait
  holder_timer_.async_wait([this, watched = lease_.holder()](const boost::system::error_code& ec) {
    if (!ec) check_holder(watched);
  });
}

void Server::check_holder(std::uint64_t watched) {
  if (!lease_.held_by(watched) || shutting_down_) return;
  const HolderLiveness liveness(config_.control.holder_silence_timeout_s);
  if (watched == ros2_.id) {
    // No connection to close: a ROS 2 source that fell silent (the deadman
    // stopped the wheels already) gives the lease back to the others.
    if (!liveness.silent(ros2_.heard_at, link_clock_.now())) return watch_holder();
    spdlog::warn("ROS 2 /cmd_vel ('{}') holds the operator lease but sent nothing for {:.1f} s: lease released",
                 ros2_.name, config_.control.holder_silence_timeout_s);
    if (auto change = lease_.timed_out(watched)) apply(*change);
    return;
  }
  const auto s = sessions_.find(watched);
  if (!s) return;
  // Bytes already in the socket buffer were heard, even if their read has
  // not run yet (a busy io thread must not cost an operator the lease).
  s->hear_unread_bytes();
  if (!liveness.silent(s->heard_at(), link_clock_.now())) return watch_holder();  // heard meanwhile
  spdlog::warn("client {} ('{}', {}) holds the operator lease but sent nothing for {:.1f} s: lease released", s->id(),
               s->name(), s->peer(), config_.control.holder_silence_timeout_s);
  // Like a takeover: the holder stays connected as a monitor and is told
  // why, in case its link comes back (apply() demotes and tells it).
  if (auto change = lease_.timed_out(watched)) apply(*change);
}

}  // namespace obms
