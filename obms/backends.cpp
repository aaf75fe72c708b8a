#include "obms/backends.hpp"

#include "hal/fake/fake_robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "sim/world.hpp"

namespace obms {

const char* known_backends() noexcept { return "sim, fake"; }

common::Result<Backend> make_backend(const Config& config) {
  Backend b;
  b.name = config.hal.backend;
  if (config.hal.backend == "sim") {
    if (config.hal.world.empty()) {
      return common::fail("bad_config", config.source + ": hal.world: the sim backend needs a world file (--world FILE)");
    }
    auto world = sim::load_world(config.hal.world);
    if (!world) return std::move(world).error();
    hal::RobotDescription description;
    sim::SimOptions options;
    b.world = world->name;
    auto robot = std::make_unique<hal::SimRobot>(std::move(*world), description, options, config.hal.seed,
                                                 config.hal.start);
    b.sim = robot.get();
    b.robot = std::move(robot);
    return b;
  }
  if (config.hal.backend == "fake") {
    b.robot = std::make_unique<hal::FakeRobot>();
    return b;
  }
  return common::fail("bad_config", config.source + ": hal.backend: unknown backend '" + config.hal.backend +
                                        "' (known: " + known_backends() + ")");
}

}  // namespace obms
