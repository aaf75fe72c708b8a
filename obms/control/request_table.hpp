#pragma once
// The one table of requests (PROTOCOL.md section 7): for each request type,
// who may send it, which lease it needs, and which thread answers it. The
// io thread checks a request against it before anything else; the control
// thread checks the lease again when it executes the command, because the
// lease may have changed hands in between.

#include <optional>
#include <span>
#include <string_view>

namespace obms {

/// Which thread answers a request.
enum class Answerer : unsigned char {
  io,       ///< the io thread, at once (ping, status, subscribe, drive, release, step)
  control,  ///< the control thread, between two ticks
  worker,   ///< the control thread hands it to the worker (file and database work)
};

/// Who may send a request.
enum class Access : unsigned char {
  anyone,          ///< monitors too (read-only requests)
  holder,          ///< the control client holding the operator lease
  holder_or_estop, ///< the holder, or a monitor when [server] monitor_may_estop (estop only)
};

struct RequestRule {
  std::string_view type;  ///< the request's "type"
  Access access;
  Answerer answerer;
  bool simulated_only;    ///< needs a simulated backend (sim_*)
};

/// Every request, in PROTOCOL.md's order.
[[nodiscard]] std::span<const RequestRule> request_table() noexcept;
/// The rule for `type`, or none for an unknown type.
[[nodiscard]] std::optional<RequestRule> find_request(std::string_view type) noexcept;
/// Whether a client may send it now: `monitor` is its role, `holder` whether
/// it holds the lease.
[[nodiscard]] bool allowed(const RequestRule& rule, bool monitor, bool holder, bool monitor_may_estop) noexcept;

}  // namespace obms
