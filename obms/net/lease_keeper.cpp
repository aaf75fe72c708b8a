#include "obms/net/lease_keeper.hpp"

namespace obms {

const char* to_string(LeaseReason r) noexcept {
  switch (r) {
    case LeaseReason::granted: return "granted";
    case LeaseReason::taken_over: return "taken_over";
    case LeaseReason::released: return "released";
    case LeaseReason::disconnected: return "disconnected";
    case LeaseReason::timed_out: return "timed_out";
  }
  return "?";
}

LeaseAdmission LeaseKeeper::admit(std::uint64_t client, bool takeover) noexcept {
  LeaseAdmission a;
  if (holder_ != 0 && holder_ != client) {
    if (!takeover || !allow_takeover_) {
      a.verdict = allow_takeover_ ? LeaseAdmission::Verdict::held : LeaseAdmission::Verdict::takeover_disabled;
      a.holder = holder_;
      return a;
    }
    a.verdict = LeaseAdmission::Verdict::taken_over;
    a.change = LeaseChange{holder_, client, LeaseReason::taken_over};
  } else {
    a.change = LeaseChange{holder_, client, LeaseReason::granted};
  }
  holder_ = client;
  a.holder = client;
  return a;
}

std::optional<LeaseChange> LeaseKeeper::end(std::uint64_t client, LeaseReason reason) noexcept {
  if (!held_by(client)) return std::nullopt;
  holder_ = 0;
  return LeaseChange{client, 0, reason};
}

std::optional<LeaseChange> LeaseKeeper::release(std::uint64_t client) noexcept {
  return end(client, LeaseReason::released);
}

std::optional<LeaseChange> LeaseKeeper::disconnected(std::uint64_t client) noexcept {
  return end(client, LeaseReason::disconnected);
}

std::optional<LeaseChange> LeaseKeeper::timed_out(std::uint64_t client) noexcept {
  return end(client, LeaseReason::timed_out);
}

}  // namespace obms
