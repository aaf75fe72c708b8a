#pragma once
// The composite robot of real boards: one part drives the wheels (serial MCM
// or CAN drives), any number of parts supply sensors (serial SCM, I2C chips),
// chosen per board by config (hal/boards/README.md). The robot stops (zero
// setpoints) whenever its emergency stop is latched or the SCM reports one.

#include <functional>
#include <string_view>
#include <memory>
#include <vector>

#include <toml++/toml.h>

#include "hal/boards/part.hpp"
#include "hal/can/can_socket.hpp"
#include "hal/serial/serial_port.hpp"

namespace hal {

namespace boards {

class BoardRobot final : public Robot {
 public:
  /// `parts` in configure order; exactly one must drive the wheels.
  BoardRobot(RobotDescription description, std::vector<std::unique_ptr<BoardPart>> parts);
  ~BoardRobot() override;

  [[nodiscard]] const RobotDescription& description() const noexcept override { return description_; }
  [[nodiscard]] Status read(common::Duration now, SensorFrame& out) noexcept override;
  [[nodiscard]] Status write(const WheelCommand& cmd) noexcept override;
  [[nodiscard]] Status emergency_stop() noexcept override;
  [[nodiscard]] Status reset_emergency_stop() noexcept override;

  /// The parts, for status pages and tests.
  [[nodiscard]] const std::vector<std::unique_ptr<BoardPart>>& parts() const noexcept { return parts_; }

 protected:
  common::Result<void> on_configure() override;
  common::Result<void> on_activate() override;
  common::Result<void> on_deactivate() override;

 private:
  RobotDescription description_;
  std::vector<std::unique_ptr<BoardPart>> parts_;
  BoardPart* motors_ = nullptr;
  bool estop_latched_ = false;  // software latch (ours)
  bool board_estop_ = false;    // the SCM's latch, as of the last read
};

}  // namespace boards

/// How make_board_robot opens devices; tests replace them to run the same
/// drivers over socketpairs. Empty = the real device.
struct BoardOpeners {
  /// Serial line for a board section name ("mcm", "scm").
  std::function<common::Result<serial::Fd>(const std::string& section, const std::string& device, int baud)> serial;
  /// CAN socket for a board section name.
  std::function<common::Result<can::CanSocket>(const std::string& section, const std::string& interface)> can;
};

/// Builds the robot from the `[boards.*]` tables of `robot_config` (a table
/// holding a `boards` table; format in hal/boards/README.md). Checks the
/// config only; devices are opened by configure(), whose errors name the
/// board, device and what is wrong ("no_device", "no_reply",
/// "protocol_version", "wrong_board"). Config errors: "bad_config".
common::Result<std::unique_ptr<Robot>> make_board_robot(const toml::table& robot_config,
                                                        const RobotDescription& description,
                                                        const BoardOpeners& openers = {});

/// Checks `boards` (the table holding the [<table_path>.<name>] tables) as
/// make_board_robot would, without opening anything, so a typo is refused
/// when the config is loaded: errors ("bad_config") read
/// "<file>: [<table_path>.<name>] unknown key 'k' (known: ...)" or
/// "<file>: <table_path>.<name>.<key>: <what is wrong>".
common::Result<void> check_board_config(const toml::table& boards, const RobotDescription& description,
                                        std::string_view file, std::string_view table_path = "boards");

}  // namespace hal
