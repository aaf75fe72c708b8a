#include "obms/net/request_router.hpp"

#include "obms/control/request_table.hpp"

namespace obms {

namespace {
RouteError refuse(std::string_view code, std::string message) { return RouteError{std::string(code), std::move(message)}; }
}  // namespace

Routed RequestRouter::route(const proto::Message& m, const Asker& asker) const {
  const std::string& t = m.type;
  if (t == "hello" || t == "auth") return refuse(proto::code::bad_message, t + ": the handshake is already done");
  const auto rule = find_request(t);
  if (!rule) return refuse(proto::code::unknown_type, "no request '" + t + "' (PROTOCOL.md section 7)");
  const bool monitor = asker.role == proto::Role::monitor;
  if (!allowed(*rule, monitor, asker.holds_lease, monitor_may_estop_)) {
    if (monitor) {
      return refuse(proto::code::forbidden, "monitors are read-only: '" + t + "' needs a control client with the lease");
    }
    return refuse(proto::code::forbidden, "'" + t + "' needs the operator lease, which this client does not hold");
  }
  if (rule->answerer == Answerer::io) {
    auto r = decode_io_request(t, m.body);
    if (!r) return RouteError{r.error().code, r.error().message};
    return std::move(*r);
  }
  if (rule->simulated_only && !simulated_) {
    return refuse(proto::code::not_simulated, t + " needs a simulated backend (this robot is real)");
  }
  auto c = decode_command(t, m.body, DecodeContext{std::string(asker.name)});
  if (!c) return RouteError{c.error().code, c.error().message};
  return std::move(*c);
}

bool RequestRouter::answered_on_io(std::string_view type) noexcept {
  const auto rule = find_request(type);
  return rule && rule->answerer == Answerer::io;
}

}  // namespace obms
