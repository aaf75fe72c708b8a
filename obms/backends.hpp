#pragma once
// The one place that turns a backend name into a hal::Robot (the lead
// extends it with serial/i2c/can). Nothing else in obms knows a backend type.

#include <memory>
#include <optional>
#include <string>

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
};

/// Builds [hal] backend. Errors ("bad_config", "io", "bad_world") name the
/// setting or file. Known names: "sim" (needs hal.world), "fake" (a robot
/// that reads maximum sonar ranges and records commands; for tests and
/// benchmarks of the daemon itself).
[[nodiscard]] common::Result<Backend> make_backend(const Config& config);

/// The backend names make_backend() knows.
[[nodiscard]] const char* known_backends() noexcept;

}  // namespace obms
