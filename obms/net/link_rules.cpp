// The link rules of issue 15 on the io thread (PROTOCOL.md section 6):
// drives stamped with sent_ms that spent too long on the link are refused
// (obms/control/transit_delay.hpp has the rule itself).

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <spdlog/spdlog.h>

#include <cstdio>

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

}  // namespace obms
