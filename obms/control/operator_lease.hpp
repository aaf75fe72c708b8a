#pragma once
// The operator lease as the control thread sees it. The io thread decides
// who holds it (obms/net/server.cpp: hello, takeover, release, disconnect)
// and posts each change to the blackboard with a new epoch; this object is
// the control thread's one copy, so the supervisor and the recording agree
// on when it changed hands.

#include <cstdint>

namespace obms {

class OperatorLease {
 public:
  /// Takes the blackboard's epoch and holder; true when the lease changed
  /// hands since the last call.
  bool update(std::uint64_t epoch, std::uint64_t holder) noexcept {
    if (epoch == epoch_) return false;
    epoch_ = epoch;
    holder_ = holder;
    return true;
  }
  [[nodiscard]] std::uint64_t epoch() const noexcept { return epoch_; }
  /// Client id of the holder, 0 = none.
  [[nodiscard]] std::uint64_t holder() const noexcept { return holder_; }
  [[nodiscard]] bool held_by(std::uint64_t client) const noexcept { return holder_ != 0 && holder_ == client; }

 private:
  std::uint64_t epoch_ = 0;
  std::uint64_t holder_ = 0;
};

}  // namespace obms
