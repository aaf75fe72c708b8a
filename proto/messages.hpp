#pragma once
// Typed views of the messages both ends need often (PROTOCOL.md sections
// 3, 8, 9): the daemon encodes telemetry from these structs and the client
// library decodes into them, so both agree field for field.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "proto/codec.hpp"

namespace proto {

/// The lease holder as seen on the wire.
struct OperatorInfo {
  std::uint64_t client_id = 0;  ///< connection number
  std::string name;             ///< the name it gave in hello
  friend bool operator==(const OperatorInfo&, const OperatorInfo&) = default;
};

/// Ground-truth pose (simulated backends only).
struct TruthPose {
  double x_m = 0.0;          ///< [m]
  double y_m = 0.0;          ///< [m]
  double heading_deg = 0.0;  ///< [deg]
  friend bool operator==(const TruthPose&, const TruthPose&) = default;
};

/// One `telemetry` message (PROTOCOL.md section 8).
struct Telemetry {
  double t_s = 0.0;                      ///< [s] control-clock time of the tick
  std::uint64_t tick = 0;                ///< control tick number
  std::string mode;                      ///< current mode
  bool learning = false;                 ///< learning flag
  std::vector<double> sonar_m;           ///< [m] one per sonar
  double heading_deg = 0.0;              ///< [deg] compass
  double caster_deg = 0.0;               ///< [deg] caster angle
  std::array<double, 2> wheel_cmd_rad_s{};   ///< [rad/s] written to the wheels
  std::array<double, 2> wheel_meas_rad_s{};  ///< [rad/s] measured
  std::optional<std::array<double, 2>> operator_cmd_rad_s;  ///< [rad/s] operator command in force
  std::optional<std::array<double, 2>> learner_out_rad_s;   ///< [rad/s] network output this tick
  std::optional<std::array<double, 2>> perturb_rad_s;       ///< [rad/s] teaching perturbation added this tick
  std::uint32_t bumpers = 0;             ///< bit i = segment i pressed
  bool estop = false;                    ///< motor power cut (latched)
  std::optional<std::string> fault;      ///< HAL fault message
  bool deadman = false;                  ///< deadman zeroed the wheels
  bool neutral_required = false;         ///< waiting for a neutral command
  bool intervention = false;             ///< operator overriding the network
  std::optional<std::uint64_t> seq;      ///< seq of the last applied drive
  std::uint32_t units = 0;               ///< network size
  std::optional<OperatorInfo> operator_info;  ///< lease holder ("operator")
  bool lockstep = false;                 ///< a client lock-steps the loop
  std::optional<TruthPose> truth;        ///< ground truth (simulated only)
  std::uint64_t dropped = 0;             ///< telemetry this client lost
  friend bool operator==(const Telemetry&, const Telemetry&) = default;
};

/// Encodes a telemetry message (type included).
[[nodiscard]] Json to_json(const Telemetry& t);
/// Decodes a telemetry message; errors name the field.
[[nodiscard]] common::Result<Telemetry> telemetry_from_json(const Json& j);
/// Encodes operator info, or null.
[[nodiscard]] Json to_json(const std::optional<OperatorInfo>& op);

/// The fields of `welcome` the client library keeps typed (the whole object
/// stays available as `raw`).
struct Welcome {
  std::int64_t version = 0;         ///< protocol version
  std::string server;               ///< daemon name/version
  std::uint64_t client_id = 0;      ///< this connection's number
  Role role = Role::monitor;        ///< as granted
  bool lease = false;               ///< holds the operator lease
  double control_rate_hz = 0.0;     ///< [Hz]
  std::string clock;                ///< "real" or "lockstep"
  std::string hal;                  ///< backend name
  bool simulated = false;           ///< sim_* requests available
  double deadman_s = 0.0;           ///< [s]
  std::size_t sonar_count = 0;      ///< sonars on the robot
  double wheel_radius_m = 0.0;      ///< [m]
  double wheel_base_m = 0.0;        ///< [m]
  double max_wheel_speed_rad_s = 0.0;  ///< [rad/s] the limit applied by the daemon
  Json raw;                         ///< the complete message
};

/// Decodes `welcome`; errors name the field.
[[nodiscard]] common::Result<Welcome> welcome_from_json(const Json& j);

/// A server-pushed `event` (PROTOCOL.md section 9), or an `error` line with
/// id null, which the client library also delivers as an event named "error".
struct Event {
  std::string name;  ///< the "event" field, or "error"
  Json body;         ///< the complete message
};

}  // namespace proto
