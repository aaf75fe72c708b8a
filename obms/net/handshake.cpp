// The handshake (PROTOCOL.md section 3): hello, the optional HMAC challenge,
// the operator lease granted or taken over, and the welcome message.

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <spdlog/spdlog.h>

#include "common/version.hpp"
#include "obms/net/server.hpp"
#include "obms/net/session.hpp"
#include "proto/auth.hpp"
#include "proto/messages.hpp"
#include "proto/text.hpp"

namespace obms {

using proto::Json;

void Server::on_message(const std::shared_ptr<Session>& s, proto::Message m) {
  switch (s->phase()) {
    case Session::Phase::hello:
      if (m.type == "hello") {
        handle_hello(s, m);
      } else {
        s->send_json(proto::make_error(m.id, proto::code::not_ready, "send hello first (PROTOCOL.md section 3)"));
      }
      return;
    case Session::Phase::auth:
      if (m.type == "auth") {
        handle_auth(s, m);
      } else {
        s->send_json(proto::make_error(m.id, proto::code::not_ready, "answer the challenge with auth first"));
      }
      return;
    case Session::Phase::ready:
      handle_request(s, m);
      return;
    case Session::Phase::closing:
      return;
  }
}

void Server::handle_hello(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto version = proto::get_uint(m.body, "version", proto::kMaxJsonInteger, "hello");
  if (!version) return s->fail_and_close(m.id, version.error().code, version.error().message);
  if (static_cast<std::int64_t>(*version) != proto::kVersion) {
    return s->fail_and_close(m.id, proto::code::bad_version,
                             "protocol version " + std::to_string(*version) + " is not supported (supported: 1)");
  }
  auto role = proto::get_string(m.body, "role", 16, "hello");
  if (!role) return s->fail_and_close(m.id, role.error().code, role.error().message);
  const auto r = proto::parse_role(*role);
  if (!r) return s->fail_and_close(m.id, proto::code::bad_field, "hello.role: '" + *role + "' is not control or monitor");
  auto name = proto::get_text(m.body, "name", 64, "hello");
  if (!name) return s->fail_and_close(m.id, name.error().code, name.error().message);
  bool takeover = false;
  if (proto::has(m.body, "takeover")) {
    auto t = proto::get_bool(m.body, "takeover", "hello");
    if (!t) return s->fail_and_close(m.id, t.error().code, t.error().message);
    // A monitor cannot hold the lease: asking to take it is a mistake the
    // client should hear about, not a flag silently dropped (issue 15).
    if (*t && *r == proto::Role::monitor) {
      return s->fail_and_close(m.id, proto::code::bad_field,
                               "hello.takeover: a monitor cannot take the operator lease (connect as control)");
    }
    takeover = *t;
  }
  s->identify(*r, *name, takeover);
  if (!token_for(*r).empty()) {
    s->challenged(proto::random_nonce_hex());
    s->send_json(proto::to_json(proto::Challenge{s->nonce()}));
    return;
  }
  grant(s);
}

void Server::handle_auth(const std::shared_ptr<Session>& s, const proto::Message& m) {
  auto mac = proto::get_string(m.body, "hmac", 128, "auth");
  if (!mac) return s->fail_and_close(m.id, mac.error().code, mac.error().message);
  const std::string expected = proto::auth_response(token_for(s->role()), s->role(), s->nonce());
  if (!proto::constant_time_equal(*mac, expected)) {
    spdlog::warn("client {} ({}) failed authentication as {}", s->id(), s->peer(), proto::to_string(s->role()));
    return s->fail_and_close(m.id, proto::code::auth_failed,
                             "wrong token for role " + std::string(proto::to_string(s->role())));
  }
  grant(s);
}

void Server::grant(const std::shared_ptr<Session>& s) {
  if (shutting_down_) return s->fail_and_close(std::nullopt, proto::code::shutting_down, "obms is stopping");
  std::optional<LeaseChange> change;
  if (s->role() == proto::Role::control) {
    const LeaseAdmission a = lease_.admit(s->id(), s->wants_takeover());
    if (!a.admitted()) {
      const auto holder = sessions_.find(a.holder);
      const std::string holder_name = holder ? holder->name() : "?";
      return s->fail_and_close(
          std::nullopt, proto::code::lease_held,
          "the operator lease is held by '" + holder_name + "' (client " + std::to_string(a.holder) + ")" +
              (a.verdict == LeaseAdmission::Verdict::held ? "; connect with takeover to take it"
                                                          : "; takeover is disabled"));
    }
    change = a.change;
  }
  s->welcomed();
  s->send_json(welcome_object(*s));  // after the admission, so welcome says lease: true
  spdlog::info("client {} '{}' ({}) welcomed as {}", s->id(), s->name(), s->peer(), proto::to_string(s->role()));
  if (change) apply(*change);
}

Json Server::welcome_object(const Session& s) const {
  proto::Welcome w;
  w.version = proto::kVersion;
  w.server = common::program_version("obms");
  w.client_id = s.id();
  w.role = s.role();
  w.lease = lease_.held_by(s.id());
  w.control_rate_hz = config_.control.rate_hz;
  w.clock = to_string(config_.control.clock);
  w.hal = info_.hal;
  w.simulated = info_.simulated;
  w.world = info_.world;
  w.world_starts = info_.world_starts;
  w.deadman_s = config_.safety.deadman_s;
  w.max_line_bytes = config_.server.max_line_bytes;
  w.modes = info_.modes;
  w.drive_modes = info_.drive_modes;
  w.max_command_age_s = config_.control.max_command_age_s;
  w.holder_silence_timeout_s = config_.control.holder_silence_timeout_s;
  w.sonar_count = info_.robot.sonars.size();
  for (const auto& sp : info_.robot.sonars) {
    w.sonar_angles_deg.push_back(sp.angle_deg);
    w.sonar_min_m.push_back(sp.min_range_m);
    w.sonar_max_m.push_back(sp.max_range_m);
  }
  w.has_compass = info_.robot.has_compass;
  w.wheel_radius_m = info_.robot.wheel_radius_m;
  w.wheel_base_m = info_.robot.wheel_base_m;
  w.robot_max_wheel_speed_rad_s = info_.robot.max_wheel_speed_rad_s;
  w.max_wheel_speed_rad_s = info_.max_wheel_speed_rad_s;
  w.max_wheel_accel_rad_s2 = info_.max_wheel_accel_rad_s2;
  return proto::to_json(w);
}

}  // namespace obms
