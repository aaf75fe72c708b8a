// make_board_robot / check_board_config: the [boards.*] config tables into
// BoardParts. Parsing (plan_boards) is separate from building so a config can
// be checked strictly at load time without opening anything.
#include <algorithm>
#include <cmath>
#include <variant>

#include "common/toml_reader.hpp"
#include "hal/boards/board_robot.hpp"
#include "hal/boards/i2c_sensors.hpp"
#include "hal/can/can_drives.hpp"
#include "hal/i2c/linux_bus.hpp"
#include "hal/serial/mcm.hpp"
#include "hal/serial/scm.hpp"

namespace hal {

namespace {

using boards::BoardPart;
using common::NumberRange;
using common::TomlTable;


// What one [boards.<name>] table asks for, checked but not yet built.
struct SerialPlan {
  std::string section;
  bool motors = false;  // serial_mcm, else serial_scm
  serial::McmConfig mcm;
  serial::ScmConfig scm;
};
struct CanPlan {
  std::string section;
  can::CanDrivesConfig config;
};
struct I2cPlan {
  std::string where;  // "boards.<name>", for part names and errors
  std::string bus;
  std::chrono::milliseconds silence{500};
  std::vector<boards::I2cDeviceConfig> devices;
};
struct BoardPlan {
  std::vector<SerialPlan> serial;
  std::vector<CanPlan> can;
  std::vector<I2cPlan> i2c;
  std::string scm_section;  // "" = no serial_scm
};

common::Result<boards::I2cTarget> parse_target(const TomlTable& t, const std::string& text,
                                               const RobotDescription& d) {
  boards::I2cTarget target;
  if (text == "compass") {
    target.kind = boards::I2cTarget::Kind::compass;
    return target;
  }
  if (text.rfind("sonar:", 0) == 0) {
    target.kind = boards::I2cTarget::Kind::sonar;
    try {
      target.index = std::stoul(text.substr(6));
    } catch (...) {
      return t.error("target", "'" + text + "': sonar index is not a number");
    }
    if (target.index >= d.sonars.size()) {
      return t.error("target", "'" + text + "': the robot has " + std::to_string(d.sonars.size()) + " sonars");
    }
    return target;
  }
  if (text.rfind("extra:", 0) == 0) {
    target.kind = boards::I2cTarget::Kind::extra;
    const std::string name = text.substr(6);
    auto it = std::find_if(d.extra_sensors.begin(), d.extra_sensors.end(), [&](const auto& e) { return e.name == name; });
    if (it == d.extra_sensors.end()) {
      return t.error("target", "'" + text + "': no extra sensor named '" + name + "' in the robot description");
    }
    target.index = static_cast<std::size_t>(it - d.extra_sensors.begin());
    return target;
  }
  return t.error("target", "'" + text + "' must be 'compass', 'sonar:N' or 'extra:NAME'");
}

// The keys shared by both serial kinds; the MCM also has a [pid] table.
common::Result<void> read_serial_link(const TomlTable& t, std::string& device, int& baud,
                                      common::Duration& silence, std::chrono::milliseconds& hello) {
  std::int64_t baud_value = 115200, silence_ms = 300, hello_ms = 500;
  COMMON_TRY(t.get_required("device", device));
  COMMON_TRY(t.get("baud", baud_value, 1200, 4000000));
  if (!serial::is_supported_baud(static_cast<int>(baud_value))) {
    return t.error("baud", std::to_string(baud_value) +
                               " is not supported (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)");
  }
  COMMON_TRY(t.get("silence_timeout_ms", silence_ms, 20, 10000));
  COMMON_TRY(t.get("hello_timeout_ms", hello_ms, 50, 10000));
  baud = static_cast<int>(baud_value);
  silence = std::chrono::milliseconds(silence_ms);
  hello = std::chrono::milliseconds(hello_ms);
  return {};
}

common::Result<I2cPlan> plan_i2c(const TomlTable& t, const RobotDescription& description) {
  I2cPlan plan;
  plan.where = t.path();
  COMMON_TRY(t.only({"kind", "bus", "silence_timeout_ms", "devices"}));
  COMMON_TRY(t.get_required("bus", plan.bus));
  std::int64_t silence_ms = 500;
  COMMON_TRY(t.get("silence_timeout_ms", silence_ms, 150, 10000));
  plan.silence = std::chrono::milliseconds(silence_ms);
  COMMON_TRY_VAR(devices, t.tables("devices"));
  if (devices->empty()) return t.table_error("needs a non-empty [[" + t.field("devices") + "]] list");
  for (const TomlTable& dt : *devices) {
    boards::I2cDeviceConfig d;
    std::string type;
    COMMON_TRY(dt.get_required("type", type));
    if (type == "srf08") {
      d.type = boards::I2cDeviceConfig::Type::srf08;
      COMMON_TRY(dt.only({"type", "address", "target", "max_range_m", "gain"}));
    } else if (type == "cmps12" || type == "cmps03") {
      d.type = boards::I2cDeviceConfig::Type::cmps;
      COMMON_TRY(dt.only({"type", "address", "target", "x_axis_bearing_deg"}));
    } else if (type == "ina226") {
      // The battery monitor: no target (it fills the frame's battery).
      d.type = boards::I2cDeviceConfig::Type::ina226;
      COMMON_TRY(dt.only({"type", "address", "shunt_ohm", "capacity_ah", "cells_in_series"}));
      std::int64_t address = i2c::ina226::kDefaultAddress;
      COMMON_TRY(dt.get("address", address, 0x03, 0x77));
      d.address = static_cast<std::uint8_t>(address);
      COMMON_TRY(dt.get("shunt_ohm", d.shunt_ohm, NumberRange::closed(1e-4, 10.0)));
      COMMON_TRY(dt.get("capacity_ah", d.capacity_ah, NumberRange::closed(0.01, 1000.0)));
      std::int64_t cells = 8;
      COMMON_TRY(dt.get("cells_in_series", cells, 1, 10));  // the INA226's bus pin takes at most 36 V
      d.cells_in_series = static_cast<std::uint32_t>(cells);
      plan.devices.push_back(d);
      continue;
    } else {
      return dt.error("type", "'" + type + "' is unknown (srf08, cmps12, cmps03, ina226)");
    }
    const bool ranger = d.type == boards::I2cDeviceConfig::Type::srf08;
    std::int64_t address = ranger ? i2c::kSrf08DefaultAddress : i2c::kCmpsDefaultAddress;
    COMMON_TRY(dt.get("address", address, 0x03, 0x77));
    d.address = static_cast<std::uint8_t>(address);
    std::string target_text = "compass";
    if (ranger) COMMON_TRY(dt.get_required("target", target_text));
    else COMMON_TRY(dt.get("target", target_text));
    COMMON_TRY_VAR(target, parse_target(dt, target_text, description));
    d.target = *target;
    double max_range_m = 3.0, x_bearing_deg = 0.0;
    std::int64_t gain = 31;
    COMMON_TRY(dt.get("max_range_m", max_range_m, NumberRange::closed(0.05, 11.0)));
    COMMON_TRY(dt.get("gain", gain, 0, 31));
    COMMON_TRY(dt.get("x_axis_bearing_deg", x_bearing_deg, NumberRange::closed(-360.0, 360.0)));
    d.max_range_m = max_range_m;
    d.gain = static_cast<std::uint8_t>(gain);
    d.x_axis_bearing_deg = x_bearing_deg;
    plan.devices.push_back(d);
  }
  return plan;
}

// Reads and checks every [boards.<name>] table; opens nothing.
common::Result<BoardPlan> plan_boards(const TomlTable& boards, const RobotDescription& description) {
  if (boards.raw() == nullptr || boards.raw()->empty()) {
    return boards.table_error("missing: add [" + boards.path() +
                              ".<name>] tables with kind = serial_mcm | serial_scm | can_drives | i2c");
  }
  COMMON_TRY_VAR(named, boards.named_tables());
  BoardPlan plan;
  int wheel_parts = 0;
  for (const auto& [section, t] : *named) {
    std::string kind;
    COMMON_TRY(t.get_required("kind", kind));
    if (kind == "serial_mcm") {
      SerialPlan p{section, true, {}, {}};
      COMMON_TRY(t.only({"kind", "device", "baud", "silence_timeout_ms", "hello_timeout_ms", "pid"}));
      COMMON_TRY(read_serial_link(t, p.mcm.device, p.mcm.baud, p.mcm.silence_timeout, p.mcm.hello_timeout));
      COMMON_TRY_VAR(pid, t.table("pid"));
      if (pid->raw() != nullptr) {
        // The MCM carries gains as 16-bit fixed point with 4 decimals.
        const auto gain_range = NumberRange::closed(0.0, 6.5535);
        serial::PidGains g;
        COMMON_TRY(pid->only({"kp", "ki", "kd"}));
        COMMON_TRY(pid->get("kp", g.kp, gain_range));
        COMMON_TRY(pid->get("ki", g.ki, gain_range));
        COMMON_TRY(pid->get("kd", g.kd, gain_range));
        p.mcm.gains = g;
      }
      plan.serial.push_back(std::move(p));
      ++wheel_parts;
    } else if (kind == "serial_scm") {
      if (!plan.scm_section.empty()) {
        return t.table_error("a second serial_scm (the first is [" + boards.field(plan.scm_section) + "])");
      }
      SerialPlan p{section, false, {}, {}};
      COMMON_TRY(t.only({"kind", "device", "baud", "silence_timeout_ms", "hello_timeout_ms"}));
      COMMON_TRY(read_serial_link(t, p.scm.device, p.scm.baud, p.scm.silence_timeout, p.scm.hello_timeout));
      plan.scm_section = section;
      plan.serial.push_back(std::move(p));
    } else if (kind == "can_drives") {
      CanPlan p{section, {}};
      std::int64_t left = 1, right = 2, silence_ms = 300;
      COMMON_TRY(t.only({"kind", "interface", "left_node", "right_node", "silence_timeout_ms"}));
      COMMON_TRY(t.get_required("interface", p.config.interface));
      COMMON_TRY(t.get("left_node", left, 1, 127));
      COMMON_TRY(t.get("right_node", right, 1, 127));
      COMMON_TRY(t.get("silence_timeout_ms", silence_ms, 20, 10000));
      if (left == right) return t.error("right_node", "left_node and right_node must differ");
      p.config.left_node = static_cast<std::uint8_t>(left);
      p.config.right_node = static_cast<std::uint8_t>(right);
      p.config.silence_timeout = std::chrono::milliseconds(silence_ms);
      plan.can.push_back(std::move(p));
      ++wheel_parts;
    } else if (kind == "i2c") {
      COMMON_TRY_VAR(p, plan_i2c(t, description));
      plan.i2c.push_back(std::move(*p));
    } else {
      return t.error("kind", "'" + kind + "' is unknown (serial_mcm, serial_scm, can_drives, i2c)");
    }
  }
  if (wheel_parts == 0) return boards.table_error("no board drives the wheels: add one with kind = serial_mcm or can_drives");
  if (wheel_parts > 1) return boards.table_error("more than one board drives the wheels (serial_mcm / can_drives)");
  // After every table: the SCM may come later in the file than its bus.
  for (const auto& p : plan.i2c) {
    if (p.bus == "scm" && plan.scm_section.empty()) {
      return TomlTable(nullptr, boards.origin(), p.where)
          .table_error("bus = \"scm\" needs a [" + boards.path() + ".*] table with kind = serial_scm");
    }
  }
  return plan;
}

}  // namespace

common::Result<void> check_board_config(const toml::table& boards, const RobotDescription& description,
                                        std::string_view file, std::string_view table_path) {
  COMMON_TRY_VAR(plan, plan_boards(TomlTable(boards, {std::string(file)}, std::string(table_path)), description));
  return {};
}

common::Result<std::unique_ptr<Robot>> make_board_robot(const toml::table& robot_config,
                                                        const RobotDescription& description,
                                                        const BoardOpeners& openers) {
  // No file name here: obms prefixes its own (and names the tables [hal.boards.*]).
  const TomlTable root(robot_config, {""}, "");
  COMMON_TRY_VAR(boards_table, root.table("boards"));
  COMMON_TRY_VAR(plan, plan_boards(*boards_table, description));

  // Serial boards first, then CAN, then I2C: an I2C bus may be the SCM's.
  std::vector<std::unique_ptr<BoardPart>> parts;
  serial::SerialScm* scm = nullptr;
  for (const SerialPlan& p : plan->serial) {
    const std::string& device = p.motors ? p.mcm.device : p.scm.device;
    const int baud = p.motors ? p.mcm.baud : p.scm.baud;
    serial::BoardLink::Opener opener;
    if (openers.serial) {
      opener = [f = openers.serial, section = p.section, device, baud] { return f(section, device, baud); };
    }
    if (p.motors) {
      parts.push_back(std::make_unique<serial::SerialMcm>(p.mcm, opener));
    } else {
      auto part = std::make_unique<serial::SerialScm>(p.scm, description, opener);
      scm = part.get();
      parts.push_back(std::move(part));
    }
  }
  for (const CanPlan& p : plan->can) {
    can::CanDrives::Opener opener;
    if (openers.can) opener = [f = openers.can, section = p.section, iface = p.config.interface] { return f(section, iface); };
    parts.push_back(std::make_unique<can::CanDrives>(p.config, opener));
  }
  for (const I2cPlan& p : plan->i2c) {
    std::unique_ptr<i2c::Bus> owned;
    i2c::Bus* borrowed = nullptr;
    if (p.bus == "scm") {
      borrowed = &scm->i2c_bus();
    } else {
      // The Linux bus is opened here, not at configure(): the part needs it
      // at construction. A missing bus is still reported before anything runs.
      auto bus = i2c::LinuxI2cBus::open(p.bus);
      if (!bus) return common::fail(bus.error().code, "[" + p.where + "] " + bus.error().message);
      owned = std::move(bus.value());
    }
    parts.push_back(std::make_unique<boards::I2cSensors>(p.where + " (" + p.bus + ")", std::move(owned), borrowed,
                                                         p.devices, p.silence));
  }
  return std::unique_ptr<Robot>(std::make_unique<boards::BoardRobot>(description, std::move(parts)));
}

}  // namespace hal
