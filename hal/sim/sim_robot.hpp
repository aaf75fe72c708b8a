#pragma once
// The simulated backend: adapts sim::Simulation to hal::Robot (and offers
// hal::SimControl), so obms and every layer above run unchanged on it.
//
// Lifecycle as in hal/robot.hpp:
//   constructor  keeps the world, description, options and seed (no checks)
//   configure()  validates them and builds the simulation with the robot at
//                `start` (default world.starts[0]); errors name the field
//   activate()   motor power on, setpoints zero
//   deactivate() setpoints zero, motor power off (the motors brake)
// read(now) advances the physics to `now` (never backwards) and fills the
// frame, including frame.truth; it works once configured. write() needs the
// active state. Expansion sensors (description.extra_sensors) are not
// simulated: frame.extra holds NaN for each.

#include <cstdint>
#include <optional>
#include <string>

#include "hal/robot.hpp"
#include "hal/sim_control.hpp"
#include "sim/simulation.hpp"

namespace hal {

/// The sim body matching a HAL description.
[[nodiscard]] sim::BodySpec to_body_spec(const RobotDescription& description);

class SimRobot final : public Robot, public SimControl {
 public:
  /// `start` indexes world.starts (checked in configure()).
  SimRobot(sim::World world, RobotDescription description, sim::SimOptions options, std::uint64_t seed,
           std::size_t start = 0);

  [[nodiscard]] const RobotDescription& description() const noexcept override { return description_; }
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status write(const WheelCommand& cmd) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;

  common::Result<void> place(const Pose2D& pose) override;
  void set_noise_scale(double scale) override;
  void reseed(std::uint64_t seed) override;
  [[nodiscard]] std::string world_name() const override { return world_.name; }

  /// The simulation behind the robot (after configure()); for tools and tests
  /// that need ground truth beyond frame.truth. Null before configure().
  [[nodiscard]] const sim::Simulation* simulation() const noexcept { return sim_ ? &*sim_ : nullptr; }

 protected:
  common::Result<void> on_configure() override;
  common::Result<void> on_activate() override;
  common::Result<void> on_deactivate() override;

 private:
  sim::World world_;
  RobotDescription description_;
  sim::SimOptions options_;
  std::uint64_t seed_;
  std::size_t start_;
  std::optional<sim::Simulation> sim_;
};

}  // namespace hal
