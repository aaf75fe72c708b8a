#include "obms/control/request_table.hpp"

#include <array>

namespace obms {

namespace {

constexpr std::array<RequestRule, 31> kRequests{{
    {"ping", Access::anyone, Answerer::io, false},
    {"status", Access::anyone, Answerer::io, false},
    {"subscribe", Access::anyone, Answerer::io, false},
    {"drive", Access::holder, Answerer::io, false},
    {"release", Access::holder, Answerer::io, false},
    {"step", Access::holder, Answerer::io, false},
    {"set_mode", Access::holder, Answerer::control, false},
    {"set_learning", Access::holder, Answerer::control, false},
    {"estop", Access::holder_or_estop, Answerer::control, false},
    {"reset", Access::holder, Answerer::control, false},
    {"model_info", Access::anyone, Answerer::control, false},
    {"model_save", Access::holder, Answerer::worker, false},
    {"model_load", Access::holder, Answerer::worker, false},
    {"model_reset", Access::holder, Answerer::control, false},
    {"model_consolidate", Access::holder, Answerer::control, false},
    {"lockstep", Access::holder, Answerer::control, false},
    {"odometry_reset", Access::holder, Answerer::control, false},
    {"sim_place", Access::holder, Answerer::control, true},
    {"sim_noise", Access::holder, Answerer::control, true},
    {"sim_reseed", Access::holder, Answerer::control, true},
    {"session_start", Access::holder, Answerer::worker, false},
    {"session_stop", Access::holder, Answerer::control, false},
    {"session_list", Access::anyone, Answerer::worker, false},
    {"replay", Access::holder, Answerer::worker, false},
    {"replay_stop", Access::holder, Answerer::control, false},
    {"retrain", Access::holder, Answerer::worker, false},
    {"episode_start", Access::holder, Answerer::control, false},
    {"episode_end", Access::holder, Answerer::control, false},
    {"episode_list", Access::anyone, Answerer::worker, false},
    {"hello", Access::anyone, Answerer::io, false},  // handshake only: refused once ready
    {"auth", Access::anyone, Answerer::io, false},   // handshake only: refused once ready
}};

}  // namespace

std::span<const RequestRule> request_table() noexcept { return kRequests; }

std::optional<RequestRule> find_request(std::string_view type) noexcept {
  for (const auto& r : kRequests) {
    if (r.type == type) return r;
  }
  return std::nullopt;
}

bool allowed(const RequestRule& rule, bool monitor, bool holder, bool monitor_may_estop) noexcept {
  switch (rule.access) {
    case Access::anyone: return true;
    case Access::holder: return holder && !monitor;
    case Access::holder_or_estop: return (holder && !monitor) || monitor_may_estop;
  }
  return false;
}

}  // namespace obms
