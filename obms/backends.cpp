#include "obms/backends.hpp"

#include <cmath>

#include "hal/boards/board_robot.hpp"
#include "hal/fake/fake_robot.hpp"
#include "hal/sim/sim_robot.hpp"
#include "sim/world.hpp"

namespace obms {

const char* known_backends() noexcept { return "sim, fake, serial (alias boards)"; }

bool is_board_backend(std::string_view name) noexcept { return name == "serial" || name == "boards"; }

namespace {

// hal/boards names its tables [boards.X]; in obms.toml they live under [hal].
std::string in_hal(std::string message) {
  for (std::size_t at = message.find("[boards"); at != std::string::npos; at = message.find("[boards", at + 5)) {
    message.replace(at, 1, "[hal.");
  }
  return message;
}

}  // namespace

common::Result<Backend> make_backend(const Config& config) {
  Backend b;
  b.name = config.hal.backend;
  if (config.hal.backend == "sim") {
    if (config.hal.world.empty()) {
      return common::fail("bad_config", config.source + ": hal.world: the sim backend needs a world file (--world FILE)");
    }
    auto world = sim::load_world(config.hal.world);
    if (!world) return std::move(world).error();
    if (config.hal.start >= world->starts.size()) {
      return common::fail("bad_config", config.source + ": hal.start: " + std::to_string(config.hal.start) + " but " +
                                            config.hal.world + " has " + std::to_string(world->starts.size()) +
                                            " start poses");
    }
    b.world = world->name;
    // Clients (rcss teach's place key) learn the starts from welcome.
    for (const auto& p : world->starts) b.world_starts.push_back({p.x_m, p.y_m, p.heading_rad * 180.0 / M_PI});
    auto robot = std::make_unique<hal::SimRobot>(std::move(*world), config.hal.description, config.hal.sim_options,
                                                 config.hal.seed, config.hal.start);
    b.sim = robot.get();
    b.robot = std::move(robot);
    return b;
  }
  if (config.hal.backend == "fake") {
    b.robot = std::make_unique<hal::FakeRobot>(config.hal.description);
    return b;
  }
  if (is_board_backend(config.hal.backend)) {
    // Devices are opened (and their protocol versions checked) by configure()
    // in Supervisor::start(); here only the tables are checked.
    toml::table robot_config;
    robot_config.insert("boards", config.hal.boards);
    auto robot = hal::make_board_robot(robot_config, config.hal.description);
    if (!robot) return common::fail(robot.error().code, config.source + ": " + in_hal(robot.error().message));
    b.robot = std::move(*robot);
    return b;
  }
  return common::fail("bad_config", config.source + ": hal.backend: unknown backend '" + config.hal.backend +
                                        "' (known: " + known_backends() + ")");
}

}  // namespace obms
