#include "store/event_detail.hpp"

#include <nlohmann/json.hpp>

namespace store::detail {

using Json = nlohmann::json;

std::string model_replaced(std::string_view action, const std::string& learner_json) {
  return Json{{"action", action}, {"learner", learner_json}}.dump();
}

std::string model_consolidated() { return Json{{"action", "consolidate"}}.dump(); }

std::string compass_reference(double heading_deg) {
  return Json{{"action", "compass_reference"}, {"heading_deg", heading_deg}}.dump();
}

std::string lease(std::uint64_t holder, std::uint64_t epoch) {
  return Json{{"lease_holder", holder}, {"lease_epoch", epoch}}.dump();
}

std::string mode(std::string_view mode, std::string_view previous, std::string_view reason) {
  return Json{{"mode", mode}, {"previous", previous}, {"reason", reason}}.dump();
}

std::string fault(std::string_view message) { return Json{{"message", message}}.dump(); }

std::string units(std::uint32_t units, std::uint32_t added) { return Json{{"units", units}, {"added", added}}.dump(); }

std::string teaching(const TeachingSettingsRecord& t, std::string_view cause) {
  return Json{{"perturb_turn", t.perturb_turn},
              {"perturb_tau_s", t.perturb_tau_s},
              {"perturb_max", t.perturb_max},
              {"perturb_max_default", t.perturb_max_default},
              {"perturb_seed", t.perturb_seed},
              {"max_wheel_speed_rad_s", t.max_wheel_speed_rad_s},
              {"sigma_rad_s", t.perturb_turn * t.max_wheel_speed_rad_s},
              {"bound_rad_s", t.perturb_max * t.max_wheel_speed_rad_s},
              {"enabled", t.perturb_turn > 0.0 && t.perturb_max > 0.0},
              {"cause", cause}}
      .dump();
}

}  // namespace store::detail
