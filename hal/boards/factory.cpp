// make_board_robot: the [boards.*] config tables into BoardParts.
#include <algorithm>
#include <cmath>

#include "hal/boards/board_robot.hpp"
#include "hal/boards/i2c_sensors.hpp"
#include "hal/can/can_drives.hpp"
#include "hal/i2c/linux_bus.hpp"
#include "hal/serial/mcm.hpp"
#include "hal/serial/scm.hpp"

namespace hal {

namespace {

using boards::BoardPart;

common::Error bad(const std::string& where, const std::string& what) {
  return common::fail("bad_config", "[" + where + "] " + what);
}

/// Reads an optional integer key within [lo, hi].
common::Result<std::int64_t> get_int(const toml::table& t, const std::string& where, const char* key,
                                     std::int64_t fallback, std::int64_t lo, std::int64_t hi) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return fallback;
  auto v = n->value<std::int64_t>();
  if (!v) return bad(where, std::string(key) + " must be an integer");
  if (*v < lo || *v > hi) {
    return bad(where, std::string(key) + " = " + std::to_string(*v) + " is out of range " + std::to_string(lo) + ".." +
                          std::to_string(hi));
  }
  return *v;
}

common::Result<double> get_double(const toml::table& t, const std::string& where, const char* key, double fallback,
                                  double lo, double hi) {
  const toml::node* n = t.get(key);
  if (n == nullptr) return fallback;
  auto v = n->value<double>();
  if (!v || !std::isfinite(*v)) return bad(where, std::string(key) + " must be a number");
  if (*v < lo || *v > hi) {
    return bad(where, std::string(key) + " = " + std::to_string(*v) + " is out of range " + std::to_string(lo) + ".." +
                          std::to_string(hi));
  }
  return *v;
}

common::Result<std::string> get_string(const toml::table& t, const std::string& where, const char* key, bool required,
                                       std::string fallback = {}) {
  const toml::node* n = t.get(key);
  if (n == nullptr) {
    if (required) return bad(where, std::string("missing key '") + key + "'");
    return fallback;
  }
  auto v = n->value<std::string>();
  if (!v || v->empty()) return bad(where, std::string(key) + " must be a non-empty string");
  return *v;
}

#define OBMS_TRY(var, expr)                        \
  auto var##_r = (expr);                           \
  if (!var##_r) return std::move(var##_r).error(); \
  auto var = std::move(var##_r.value())

common::Result<boards::I2cTarget> parse_target(const std::string& where, const std::string& text,
                                               const RobotDescription& d) {
  boards::I2cTarget t;
  if (text == "compass") {
    t.kind = boards::I2cTarget::Kind::compass;
    return t;
  }
  if (text.rfind("sonar:", 0) == 0) {
    t.kind = boards::I2cTarget::Kind::sonar;
    try {
      t.index = std::stoul(text.substr(6));
    } catch (...) {
      return bad(where, "target '" + text + "': sonar index is not a number");
    }
    if (t.index >= d.sonars.size()) {
      return bad(where, "target '" + text + "': the robot has " + std::to_string(d.sonars.size()) + " sonars");
    }
    return t;
  }
  if (text.rfind("extra:", 0) == 0) {
    t.kind = boards::I2cTarget::Kind::extra;
    const std::string name = text.substr(6);
    auto it = std::find_if(d.extra_sensors.begin(), d.extra_sensors.end(), [&](const auto& e) { return e.name == name; });
    if (it == d.extra_sensors.end()) {
      return bad(where, "target '" + text + "': no extra sensor named '" + name + "' in the robot description");
    }
    t.index = static_cast<std::size_t>(it - d.extra_sensors.begin());
    return t;
  }
  return bad(where, "target '" + text + "' must be 'compass', 'sonar:N' or 'extra:NAME'");
}

}  // namespace

common::Result<std::unique_ptr<Robot>> make_board_robot(const toml::table& robot_config,
                                                        const RobotDescription& description,
                                                        const BoardOpeners& openers) {
  const toml::table* boards_table = robot_config["boards"].as_table();
  if (boards_table == nullptr || boards_table->empty()) {
    return bad("boards", "missing: add [boards.<name>] tables with kind = serial_mcm | serial_scm | can_drives | i2c");
  }
  // Serial boards first, then CAN, then I2C: an I2C bus may be the SCM's.
  std::vector<std::unique_ptr<BoardPart>> serial_parts, can_parts, i2c_parts;
  serial::SerialScm* scm = nullptr;
  std::string scm_section;
  int wheel_parts = 0;
  struct Pending {
    std::string where;
    const toml::table* t;
  };
  std::vector<Pending> pending_i2c;

  for (const auto& [key, node] : *boards_table) {
    const std::string section(key.str());
    const std::string where = "boards." + section;
    const toml::table* t = node.as_table();
    if (t == nullptr) return bad(where, "must be a table");
    OBMS_TRY(kind, get_string(*t, where, "kind", true));
    if (kind == "serial_mcm" || kind == "serial_scm") {
      OBMS_TRY(device, get_string(*t, where, "device", true));
      OBMS_TRY(baud, get_int(*t, where, "baud", 115200, 1200, 4000000));
      if (!serial::is_supported_baud(static_cast<int>(baud))) {
        return bad(where, "baud = " + std::to_string(baud) +
                              " is not supported (9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600)");
      }
      OBMS_TRY(silence_ms, get_int(*t, where, "silence_timeout_ms", 300, 20, 10000));
      OBMS_TRY(hello_ms, get_int(*t, where, "hello_timeout_ms", 500, 50, 10000));
      serial::BoardLink::Opener opener;
      if (openers.serial) {
        opener = [f = openers.serial, section, device, b = static_cast<int>(baud)] { return f(section, device, b); };
      }
      if (kind == "serial_mcm") {
        serial::McmConfig c;
        c.device = device;
        c.baud = static_cast<int>(baud);
        c.silence_timeout = std::chrono::milliseconds(silence_ms);
        c.hello_timeout = std::chrono::milliseconds(hello_ms);
        if (const toml::table* pid = (*t)["pid"].as_table()) {
          serial::PidGains g;
          OBMS_TRY(kp, get_double(*pid, where + ".pid", "kp", 0.0, 0.0, 6.5535));
          OBMS_TRY(ki, get_double(*pid, where + ".pid", "ki", 0.0, 0.0, 6.5535));
          OBMS_TRY(kd, get_double(*pid, where + ".pid", "kd", 0.0, 0.0, 6.5535));
          g.kp = kp;
          g.ki = ki;
          g.kd = kd;
          c.gains = g;
        }
        serial_parts.push_back(std::make_unique<serial::SerialMcm>(c, opener));
        ++wheel_parts;
      } else {
        if (scm != nullptr) return bad(where, "a second serial_scm (the first is [boards." + scm_section + "])");
        serial::ScmConfig c;
        c.device = device;
        c.baud = static_cast<int>(baud);
        c.silence_timeout = std::chrono::milliseconds(silence_ms);
        c.hello_timeout = std::chrono::milliseconds(hello_ms);
        auto part = std::make_unique<serial::SerialScm>(c, description, opener);
        scm = part.get();
        scm_section = section;
        serial_parts.push_back(std::move(part));
      }
    } else if (kind == "can_drives") {
      can::CanDrivesConfig c;
      OBMS_TRY(iface, get_string(*t, where, "interface", true));
      OBMS_TRY(left, get_int(*t, where, "left_node", 1, 1, 127));
      OBMS_TRY(right, get_int(*t, where, "right_node", 2, 1, 127));
      OBMS_TRY(silence_ms, get_int(*t, where, "silence_timeout_ms", 300, 20, 10000));
      if (left == right) return bad(where, "left_node and right_node must differ");
      c.interface = iface;
      c.left_node = static_cast<std::uint8_t>(left);
      c.right_node = static_cast<std::uint8_t>(right);
      c.silence_timeout = std::chrono::milliseconds(silence_ms);
      can::CanDrives::Opener opener;
      if (openers.can) opener = [f = openers.can, section, iface] { return f(section, iface); };
      can_parts.push_back(std::make_unique<can::CanDrives>(c, opener));
      ++wheel_parts;
    } else if (kind == "i2c") {
      pending_i2c.push_back({where, t});
    } else {
      return bad(where, "kind = '" + kind + "' is unknown (serial_mcm, serial_scm, can_drives, i2c)");
    }
  }
  if (wheel_parts == 0) return bad("boards", "no board drives the wheels: add one with kind = serial_mcm or can_drives");
  if (wheel_parts > 1) return bad("boards", "more than one board drives the wheels (serial_mcm / can_drives)");

  for (const auto& p : pending_i2c) {
    OBMS_TRY(bus_name, get_string(*p.t, p.where, "bus", true));
    OBMS_TRY(silence_ms, get_int(*p.t, p.where, "silence_timeout_ms", 500, 150, 10000));
    const toml::array* devs = (*p.t)["devices"].as_array();
    if (devs == nullptr || devs->empty()) return bad(p.where, "needs a non-empty [[" + p.where + ".devices]] list");
    std::vector<boards::I2cDeviceConfig> devices;
    for (std::size_t i = 0; i < devs->size(); ++i) {
      const std::string dw = p.where + ".devices[" + std::to_string(i) + "]";
      const toml::table* dt = (*devs)[i].as_table();
      if (dt == nullptr) return bad(dw, "must be a table");
      boards::I2cDeviceConfig d;
      OBMS_TRY(type, get_string(*dt, dw, "type", true));
      if (type == "srf08") {
        d.type = boards::I2cDeviceConfig::Type::srf08;
      } else if (type == "cmps12" || type == "cmps03") {
        d.type = boards::I2cDeviceConfig::Type::cmps;
      } else {
        return bad(dw, "type = '" + type + "' is unknown (srf08, cmps12, cmps03)");
      }
      const std::int64_t default_address =
          d.type == boards::I2cDeviceConfig::Type::srf08 ? i2c::kSrf08DefaultAddress : i2c::kCmpsDefaultAddress;
      OBMS_TRY(address, get_int(*dt, dw, "address", default_address, 0x03, 0x77));
      d.address = static_cast<std::uint8_t>(address);
      OBMS_TRY(target_text, get_string(*dt, dw, "target", d.type == boards::I2cDeviceConfig::Type::srf08, "compass"));
      OBMS_TRY(target, parse_target(dw, target_text, description));
      d.target = target;
      OBMS_TRY(max_range, get_double(*dt, dw, "max_range_m", 3.0, 0.05, 11.0));
      OBMS_TRY(gain, get_int(*dt, dw, "gain", 31, 0, 31));
      OBMS_TRY(x_bearing, get_double(*dt, dw, "x_axis_bearing_deg", 0.0, -360.0, 360.0));
      d.max_range_m = max_range;
      d.gain = static_cast<std::uint8_t>(gain);
      d.x_axis_bearing_deg = x_bearing;
      devices.push_back(d);
    }
    std::unique_ptr<i2c::Bus> owned;
    i2c::Bus* borrowed = nullptr;
    if (bus_name == "scm") {
      if (scm == nullptr) return bad(p.where, "bus = \"scm\" needs a [boards.*] table with kind = serial_scm");
      borrowed = &scm->i2c_bus();
    } else {
      // The Linux bus is opened here, not at configure(): the part needs it
      // at construction. A missing bus is still reported before anything runs.
      auto bus = i2c::LinuxI2cBus::open(bus_name);
      if (!bus) return common::fail(bus.error().code, "[" + p.where + "] " + bus.error().message);
      owned = std::move(bus.value());
    }
    i2c_parts.push_back(std::make_unique<boards::I2cSensors>(p.where + " (" + bus_name + ")", std::move(owned),
                                                             borrowed, std::move(devices),
                                                             std::chrono::milliseconds(silence_ms)));
  }

  std::vector<std::unique_ptr<BoardPart>> parts;
  for (auto* list : {&serial_parts, &can_parts, &i2c_parts}) {
    for (auto& part : *list) parts.push_back(std::move(part));
  }
  return std::unique_ptr<Robot>(std::make_unique<boards::BoardRobot>(description, std::move(parts)));
}

}  // namespace hal
