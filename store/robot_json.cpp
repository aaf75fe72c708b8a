#include "store/robot_json.hpp"

// GCC 12 at -O2 reports a null dereference inside nlohmann's inlined
// accessors (a false positive); silence it for this file only.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <nlohmann/json.hpp>

#include <limits>

namespace store {

std::string robot_to_json(const hal::RobotDescription& d) {
  nlohmann::json sonars = nlohmann::json::array();
  for (const auto& s : d.sonars) {
    sonars.push_back({{"angle_deg", s.angle_deg},
                      {"half_angle_deg", s.half_angle_deg},
                      {"min_range_m", s.min_range_m},
                      {"max_range_m", s.max_range_m}});
  }
  nlohmann::json extra = nlohmann::json::array();
  for (const auto& e : d.extra_sensors) extra.push_back({{"name", e.name}, {"unit", e.unit}});
  const nlohmann::json j = {
      {"mass_kg", d.mass_kg},
      {"body_radius_m", d.body_radius_m},
      {"wheel_radius_m", d.wheel_radius_m},
      {"wheel_base_m", d.wheel_base_m},
      {"max_wheel_speed_rad_s", d.max_wheel_speed_rad_s},
      {"encoder_ticks_per_rev", d.encoder_ticks_per_rev},
      {"sonar_ping_interval_s", d.sonar_ping_interval_s},
      {"sonars", sonars},
      {"extra_sensors", extra},
      {"has_compass", d.has_compass},
      {"has_caster_sensor", d.has_caster_sensor},
  };
  return j.dump();
}

common::Result<hal::RobotDescription> robot_from_json(const std::string& text) {
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (!j.is_object()) return common::fail("bad_robot_json", "robot_json is not a JSON object");
  hal::RobotDescription d;
  std::string key;
  try {
    auto get = [&](const char* k, auto& into) {
      key = k;
      if (j.contains(k)) j.at(k).get_to(into);
    };
    get("mass_kg", d.mass_kg);
    get("body_radius_m", d.body_radius_m);
    get("wheel_radius_m", d.wheel_radius_m);
    get("wheel_base_m", d.wheel_base_m);
    get("max_wheel_speed_rad_s", d.max_wheel_speed_rad_s);
    // nlohmann converts a double or a negative number to uint32_t with a
    // plain cast, which is undefined for 1e300 (found by fuzz_store): only
    // an unsigned integer that fits is a tick count.
    key = "encoder_ticks_per_rev";
    if (j.contains(key)) {
      const auto& v = j.at(key);
      if (!v.is_number_unsigned() || v.get<std::uint64_t>() > std::numeric_limits<std::uint32_t>::max()) {
        return common::fail("bad_robot_json", "robot_json: key \"encoder_ticks_per_rev\": expected an integer in [0, " +
                                                  std::to_string(std::numeric_limits<std::uint32_t>::max()) + "], got " +
                                                  v.dump());
      }
      d.encoder_ticks_per_rev = static_cast<std::uint32_t>(v.get<std::uint64_t>());
    }
    get("sonar_ping_interval_s", d.sonar_ping_interval_s);
    get("has_compass", d.has_compass);
    get("has_caster_sensor", d.has_caster_sensor);
    key = "sonars";
    if (j.contains("sonars")) {
      d.sonars.clear();
      for (const auto& s : j.at("sonars")) {
        hal::SonarSpec spec;
        spec.angle_deg = s.value("angle_deg", spec.angle_deg);
        spec.half_angle_deg = s.value("half_angle_deg", spec.half_angle_deg);
        spec.min_range_m = s.value("min_range_m", spec.min_range_m);
        spec.max_range_m = s.value("max_range_m", spec.max_range_m);
        d.sonars.push_back(spec);
      }
      if (d.sonars.size() > hal::kMaxSonars) {
        return common::fail("bad_robot_json", "robot_json: " + std::to_string(d.sonars.size()) +
                                                  " sonars, at most " + std::to_string(hal::kMaxSonars));
      }
    }
    key = "extra_sensors";
    if (j.contains("extra_sensors")) {
      for (const auto& e : j.at("extra_sensors")) {
        d.extra_sensors.push_back({e.value("name", std::string{}), e.value("unit", std::string{})});
      }
      // A SensorFrame holds at most kMaxExtraSensors values; a replay of a
      // longer list would describe sensors that no frame can carry.
      if (d.extra_sensors.size() > hal::kMaxExtraSensors) {
        return common::fail("bad_robot_json", "robot_json: " + std::to_string(d.extra_sensors.size()) +
                                                  " extra sensors, at most " + std::to_string(hal::kMaxExtraSensors));
      }
    }
  } catch (const nlohmann::json::exception& e) {
    return common::fail("bad_robot_json", "robot_json: key \"" + key + "\": " + e.what());
  }
  return d;
}

}  // namespace store
