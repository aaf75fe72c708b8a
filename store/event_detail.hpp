#pragma once
// The `detail` column of the events table (SCHEMA.md "events"): one builder
// per kind of event the daemon logs, so the JSON of the store's own format
// is written in the store layer, next to the reader and retrain that parse
// it, and the daemon's control thread only passes values.

#include <cstdint>
#include <string>
#include <string_view>

namespace store::detail {

/// kind "model": the network was replaced ("reset", "load") with its learner file text.
[[nodiscard]] std::string model_replaced(std::string_view action, const std::string& learner_json);
/// kind "model", action "consolidate": a least-squares refit at this tick.
[[nodiscard]] std::string model_consolidated();
/// kind "model", action "compass_reference": the heading the compass input is measured from.
[[nodiscard]] std::string compass_reference(double heading_deg);
/// kind "connection": who holds the operator lease now (0 = nobody).
[[nodiscard]] std::string lease(std::uint64_t holder, std::uint64_t epoch);
/// kind "mode" or "estop": the mode entered, the one left and why.
[[nodiscard]] std::string mode(std::string_view mode, std::string_view previous, std::string_view reason);
/// kind "fault": the HAL's message.
[[nodiscard]] std::string fault(std::string_view message);
/// kind "unit": the network's size and how many units were added.
[[nodiscard]] std::string units(std::uint32_t units, std::uint32_t added);

/// kind "teaching": the teaching perturbation's settings in force, and why they were logged.
struct TeachingSettingsRecord {
  double perturb_turn = 0.0;       ///< sigma, fraction of max_wheel_speed_rad_s
  double perturb_tau_s = 0.0;      ///< [s]
  double perturb_max = 0.0;        ///< bound, fraction of max_wheel_speed_rad_s
  bool perturb_max_default = true;
  std::uint64_t perturb_seed = 0;
  double max_wheel_speed_rad_s = 0.0;
};
[[nodiscard]] std::string teaching(const TeachingSettingsRecord& t, std::string_view cause);

}  // namespace store::detail
