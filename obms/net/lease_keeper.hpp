#pragma once
// The one owner of the operator lease on the io side (PROTOCOL.md section
// 4). Every way the lease can change hands goes through it: a control client
// welcomed (granted, or taken over), `release`, a disconnect, and the silent
// holder rule. Each event names the client it is about, and an event about
// a client that does not hold the lease changes nothing: the old holder
// leaving after a takeover cannot end the new holder's lease, by
// construction (issue 26, bug 1).
//
// Pure (no sockets, no clock): the server applies the LeaseChange it
// returns (blackboard, events, the lease_lost line, the silence timer), and
// unit tests drive it directly.

#include <cstdint>
#include <optional>
#include <string_view>

namespace obms {

/// Why the lease changed hands (the wire's `lease` event `reason`).
enum class LeaseReason : std::uint8_t { granted, taken_over, released, disconnected, timed_out };
/// Wire name of a reason.
[[nodiscard]] const char* to_string(LeaseReason r) noexcept;

/// A change of holder to apply: `previous` lost it (0 = nobody held it),
/// `holder` has it now (0 = nobody).
struct LeaseChange {
  std::uint64_t previous = 0;
  std::uint64_t holder = 0;
  LeaseReason reason = LeaseReason::granted;
};

/// What a control client's request for the lease at `welcome` gave.
struct LeaseAdmission {
  enum class Verdict : std::uint8_t {
    granted,           ///< nobody held it, or the client already does
    taken_over,        ///< moved from the previous holder (`change.previous`)
    held,              ///< another client holds it and the client did not ask to take it over
    takeover_disabled, ///< another client holds it and [server] allow_takeover is false
  };
  Verdict verdict = Verdict::granted;
  std::uint64_t holder = 0;           ///< the holder when refused
  std::optional<LeaseChange> change;  ///< the change to apply when admitted
  [[nodiscard]] bool admitted() const noexcept { return verdict == Verdict::granted || verdict == Verdict::taken_over; }
};

class LeaseKeeper {
 public:
  explicit LeaseKeeper(bool allow_takeover) noexcept : allow_takeover_(allow_takeover) {}

  /// Client id of the holder, 0 = none.
  [[nodiscard]] std::uint64_t holder() const noexcept { return holder_; }
  [[nodiscard]] bool held_by(std::uint64_t client) const noexcept { return client != 0 && holder_ == client; }

  /// A control client finished its handshake and asks for the lease
  /// (`takeover`: hello.takeover).
  [[nodiscard]] LeaseAdmission admit(std::uint64_t client, bool takeover) noexcept;
  /// `release` from `client`: ends its lease; nothing when it does not hold it.
  [[nodiscard]] std::optional<LeaseChange> release(std::uint64_t client) noexcept;
  /// `client`'s connection is gone: ends its lease if it holds it.
  [[nodiscard]] std::optional<LeaseChange> disconnected(std::uint64_t client) noexcept;
  /// Nothing arrived from `client` for the silence timeout: ends its lease if
  /// it still holds it.
  [[nodiscard]] std::optional<LeaseChange> timed_out(std::uint64_t client) noexcept;

 private:
  std::optional<LeaseChange> end(std::uint64_t client, LeaseReason reason) noexcept;

  bool allow_takeover_;
  std::uint64_t holder_ = 0;
};

}  // namespace obms
