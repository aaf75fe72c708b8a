#pragma once
// The robot description as stored in sessions.robot_json (SCHEMA.md), so a
// replay can present the same body and sensors that were recorded.

#include <string>

#include "common/result.hpp"
#include "hal/robot.hpp"

namespace store {

/// Writes every field of `d` as a JSON object (units in the key names).
[[nodiscard]] std::string robot_to_json(const hal::RobotDescription& d);
/// Reads what robot_to_json wrote; missing keys keep their defaults, a
/// malformed document or value is an error naming the key ("bad_robot_json").
common::Result<hal::RobotDescription> robot_from_json(const std::string& text);

}  // namespace store
