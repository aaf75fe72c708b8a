#pragma once
// Where a welcomed client's request goes (io thread), driven by the one
// request table (obms/control/request_table.hpp): who may send it, then by
// its Answerer column either a typed io request (answered by the server on
// the io thread) or a typed Command for the control loop. Every request is
// decoded here, so nothing after the router parses JSON. Pure: no sockets,
// no daemon state but the caller's role and lease, so tests drive it
// directly.

#include <string>
#include <string_view>
#include <variant>

#include "common/result.hpp"
#include "obms/control/commands.hpp"
#include "obms/net/request_decoder.hpp"
#include "proto/codec.hpp"

namespace obms {

/// A request the router refused, with PROTOCOL.md's code.
struct RouteError {
  std::string code;
  std::string message;
};

/// What became of a request.
using Routed = std::variant<RouteError, IoRequest, Command>;

/// Who is asking.
struct Asker {
  proto::Role role = proto::Role::monitor;
  bool holds_lease = false;
  std::string_view name;  ///< its hello name (session_start's default operator)
};

class RequestRouter {
 public:
  /// `simulated`: sim_* requests are available; `monitor_may_estop`: [server].
  RequestRouter(bool simulated, bool monitor_may_estop) noexcept
      : simulated_(simulated), monitor_may_estop_(monitor_may_estop) {}

  /// Routes one request of a welcomed client.
  [[nodiscard]] Routed route(const proto::Message& m, const Asker& asker) const;
  /// Whether `type` is answered on the io thread (the table's Answerer io):
  /// such a request waits for the same client's pending loop requests.
  [[nodiscard]] static bool answered_on_io(std::string_view type) noexcept;

 private:
  bool simulated_;
  bool monitor_may_estop_;
};

}  // namespace obms
