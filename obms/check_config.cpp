#include "obms/check_config.hpp"

#include <algorithm>

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <filesystem>

#include "obms/backends.hpp"
#include "obms/daemon.hpp"

namespace obms {

namespace {

namespace fs = std::filesystem;

common::Error bad(const Config& c, const std::string& key, const std::string& what) {
  return common::fail("bad_config", c.source + ": " + key + ": " + what);
}

// A path that must exist (a device node, a bus): stat only, never open().
common::Result<void> must_exist(const Config& c, const std::string& key, const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return bad(c, key, path + ": " + std::strerror(errno));
  return {};
}

}  // namespace

std::vector<std::string> config_warnings(const Config& c) {
  std::vector<std::string> w;
  if (c.hal.backend == "sim" || c.hal.backend == "fake") {
    w.push_back("hal.backend = \"" + c.hal.backend + "\": obms drives a " +
                (c.hal.backend == "sim" ? "simulated" : "test-double") +
                " robot, not the boards; set \"serial\" and [hal.boards.*] on the robot");
  }
  const bool beyond_loopback = !is_loopback_host(c.server.listen_host);
  if (beyond_loopback) {
    switch (listen_verdict(c)) {
      case ListenVerdict::loopback_fallback:
        w.push_back("server.listen = \"" + c.server.listen_host + "\" with no [auth] token: obms serves on 127.0.0.1 "
                    "only; set auth.control_token_file and auth.monitor_token_file to serve the network");
        break;
      case ListenVerdict::serve:
        if (c.auth.monitor_token.empty()) {
          w.push_back("auth.monitor_token_file is not set and server.listen = \"" + c.server.listen_host +
                      "\" is not loopback: anyone who reaches the port watches the robot as a monitor");
        }
        break;
      case ListenVerdict::refuse:
        break;  // check_startup reports it as an error
    }
    if (!c.server.monitor_may_estop && c.server.max_clients > 1) {
      w.push_back("server.monitor_may_estop = false while several clients may connect from the network "
                  "(server.max_clients = " + std::to_string(c.server.max_clients) +
                  "): only the lease holder can stop the robot; the others watching cannot send estop");
    }
  }
  if (c.foxglove.enabled && !is_loopback_host(c.foxglove.listen_host)) {
    w.push_back("foxglove.listen = \"" + c.foxglove.listen_host +
                "\" is not loopback: the bridge shows every reading and event to anyone who reaches it, with no token");
  }
  if (c.ros2.enabled) {
    const bool loopback_only = !c.ros2.interfaces.empty() &&
                               std::all_of(c.ros2.interfaces.begin(), c.ros2.interfaces.end(), is_loopback_host);
    if (!loopback_only) {
      w.push_back(std::string("ros2.enabled = true") + (c.ros2.interfaces.empty() ? " on every interface" : "") +
                  ": DDS has no authentication; anyone who reaches " +
                  (c.ros2.interfaces.empty() ? "this host's networks" : "ros2.interfaces") + " on domain " +
                  std::to_string(c.ros2.domain_id) + " reads every ROS 2 topic");
      if (c.ros2.cmd_vel) {
        w.push_back(std::string("ros2.cmd_vel = true") + (c.ros2.interfaces.empty() ? " on every interface" : "") +
                    ": anyone who reaches " +
                    (c.ros2.interfaces.empty() ? "this host's networks" : "ros2.interfaces") +
                    " can drive the robot through /cmd_vel when nobody holds the lease" +
                    (c.ros2.allow_takeover ? ", and take the lease from its holder (ros2.allow_takeover)" : ""));
      }
    }
  }
  if (c.mqtt.enabled && c.mqtt.tls_ca_file.empty() && !is_loopback_host(c.mqtt.broker_host)) {
    w.push_back("mqtt.tls_ca_file is not set and mqtt.broker = \"" + c.mqtt.broker_host +
                "\" is not loopback: status, telemetry and the password travel unencrypted");
  }
  return w;
}

common::Result<void> check_startup(const Config& c) {
  COMMON_TRY(validate(c));
  if (listen_verdict(c) == ListenVerdict::refuse) return common::fail("bad_config", listen_refusal(c));
  auto backend = make_backend(c);
  if (!backend) return std::move(backend).error();
  if (is_board_backend(c.hal.backend)) {
    for (auto&& [name, board] : c.hal.boards) {
      const auto* table = board.as_table();
      if (table == nullptr) continue;
      const std::string where = "hal.boards." + std::string(name.str());
      if (const auto* device = table->get_as<std::string>("device")) {
        COMMON_TRY(must_exist(c, where + ".device", device->get()));
      }
      if (const auto* bus = table->get_as<std::string>("bus"); bus != nullptr && bus->get() != "scm") {
        COMMON_TRY(must_exist(c, where + ".bus", bus->get()));
      }
    }
  }
  std::error_code ec;
  if (!c.store.db.empty()) {
    const fs::path dir = fs::path(c.store.db).parent_path();
    if (!dir.empty() && !fs::is_directory(dir, ec)) {
      return bad(c, "store.db", c.store.db + ": the directory " + dir.string() + " does not exist");
    }
  }
  if (fs::exists(c.model.dir, ec) && !fs::is_directory(c.model.dir, ec)) {
    return bad(c, "model.dir", c.model.dir + " is not a directory");
  }
  return {};
}

}  // namespace obms
