#pragma once
// The one place that turns a backend name into a hal::Robot (the lead
// extends it with serial/i2c/can). Nothing else in obms knows a backend type.

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "hal/sim_control.hpp"
#include "obms/config.hpp"

namespace obms {

/// A constructed (not yet configured) backend.
struct Backend {
  std::unique_ptr<hal::Robot> robot;   ///< the hardware (or its simulation)
  hal::SimControl* sim = nullptr;      ///< non-null for simulated backends (same object as robot)
  std::string name;                    ///< [hal] backend
  std::optional<std::string> world;    ///< simulated world's name
  std::vector<std::array<double, 3>> world_starts;  ///< simulated: the world's starts [m, m, deg]
};

/// Builds [hal] backend. Errors ("bad_config", "io", "bad_world") name the
/// setting or file. Known names: "sim" (needs hal.world), "fake" (a robot
/// that reads maximum sonar ranges and records commands; for tests and
/// benchmarks of the daemon itself), "serial" or its alias "boards" (the
/// real boards of [hal.boards.*], hal/boards/README.md; devices are opened
/// by Robot::configure(), so a missing device fails Daemon::start()).
/// Every backend uses the body of [hal.robot]; sim also [hal.sim].
[[nodiscard]] common::Result<Backend> make_backend(const Config& config);

/// The backend names make_backend() knows.
[[nodiscard]] const char* known_backends() noexcept;

/// True for "serial" and "boards" (the same backend).
[[nodiscard]] bool is_board_backend(std::string_view name) noexcept;

}  // namespace obms
