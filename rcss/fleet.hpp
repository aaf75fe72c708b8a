#pragma once
// rcss fleet: every robot that publishes to an MQTT broker (proto/MQTT.md),
// read from the retained status topics: mode, learning flag, units,
// operator, session and when it was last seen; robots that went offline
// are marked. Read-only: nothing is ever published.

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "proto/codec.hpp"
#include "rcss/monitor.hpp"

namespace rcss {

struct BrokerOptions {
  std::string host = "127.0.0.1";
  std::uint16_t port = 1883;
  std::string topic_prefix = "obms";
  std::string username;       ///< "" = anonymous
  std::string password_file;  ///< refused when others can read it
  std::string tls_ca_file;    ///< TLS when set
  std::string tls_cert_file;  ///< client certificate (with tls_key_file)
  std::string tls_key_file;
};

/// One robot as its last status message describes it.
struct FleetEntry {
  std::string name;
  proto::Json status;        ///< the status payload (state online/offline, mode, ...)
  double seen_ago_s = -1.0;  ///< since its sent_unix_ms; < 0 when unknown
};

/// Connects, reads the retained status of every robot under the prefix for
/// `wait_s` seconds, and returns them sorted by name. Errors: "connect_failed"
/// (broker unreachable or refused, naming it and why), "usage" (credentials).
[[nodiscard]] common::Result<std::vector<FleetEntry>> read_fleet(const BrokerOptions& options, double wait_s);

/// rcss monitor --broker --robot: the live view (rcss/monitor.hpp's frame)
/// or, with `json`, the telemetry as NDJSON, fed from `<prefix>/<robot>/telemetry`
/// and its status; until `count` telemetry messages (none: until a signal,
/// reported in `signal_out`).
[[nodiscard]] common::Result<void> run_broker_monitor(const BrokerOptions& options, const std::string& robot, bool json,
                                                      std::optional<std::uint64_t> count, std::FILE* out, int& signal_out);

/// The sonar geometry of a robot's MQTT status (`robot.sonar_angles_deg`,
/// `robot.sonar_max_m`, proto/MQTT.md) into the monitor frame, so the
/// broker's view labels each sonar with its angle as the TCP view does.
/// A status without them (offline, or an older obms) leaves the frame as it was.
void apply_robot_geometry(const proto::Json& status, MonitorFrame& frame);

/// The table rcss fleet prints (one line per robot, a header first).
[[nodiscard]] std::string fleet_table(const std::vector<FleetEntry>& fleet);

}  // namespace rcss
