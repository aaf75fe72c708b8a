#pragma once
// Typed server -> client messages (PROTOCOL.md sections 2, 3, 8, 9, 11): the
// daemon encodes from these structs and the client library decodes into
// them, so both agree field for field. Each message has `to_json` (the
// exact object the server sends, "type" included) and `*_from_json`, whose
// errors are missing_field / bad_field with a message naming the field as
// "<message>.<field>". Unknown fields are ignored when decoding (PROTOCOL.md
// section 1: newer servers may add fields).

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "common/result.hpp"
#include "proto/codec.hpp"
#include "proto/errors.hpp"

namespace proto {

/// A client as others see it: the lease holder in telemetry and `lease`
/// events, the new holder in `lease_lost`.
struct OperatorInfo {
  std::uint64_t client_id = 0;  ///< connection number
  std::string name;             ///< the name it gave in hello
  friend bool operator==(const OperatorInfo&, const OperatorInfo&) = default;
};

/// Encodes operator info, or null.
[[nodiscard]] Json to_json(const std::optional<OperatorInfo>& op);

// ---------------------------------------------------------------------------
// Replies and errors (section 2)

/// `{"type":"reply","id":..,"result":{..}}`. The result stays JSON: its
/// shape depends on the request (section 7 lists each).
struct Reply {
  std::uint64_t id = 0;            ///< the request's id
  Json result = Json::object();    ///< the request's result object
  friend bool operator==(const Reply&, const Reply&) = default;
};

[[nodiscard]] Json to_json(const Reply& r);
/// Decodes a reply; `result` must be an object.
[[nodiscard]] common::Result<Reply> reply_from_json(const Json& j);

/// `{"type":"error","id":..|null,"error":{"code":..,"message":..}}`.
struct ErrorReply {
  std::optional<std::uint64_t> id;  ///< the failed request's id; null for a request without id or an unparsable line
  ErrorCode code = ErrorCode::internal;  ///< what went wrong
  std::string message;              ///< for a person: names the field, value or mode
  friend bool operator==(const ErrorReply&, const ErrorReply&) = default;
};

[[nodiscard]] Json to_json(const ErrorReply& e);
/// Decodes an error line. A code this library does not know is bad_field
/// (naming error.code), so callers that must survive newer servers match on
/// the raw string instead (Client::request does).
[[nodiscard]] common::Result<ErrorReply> error_reply_from_json(const Json& j);

// ---------------------------------------------------------------------------
// Handshake (section 3)

/// `{"type":"challenge","nonce":..}`: the server wants an HMAC of the nonce.
struct Challenge {
  std::string nonce;  ///< 64 lowercase hex digits, fresh per connection
  friend bool operator==(const Challenge&, const Challenge&) = default;
};

[[nodiscard]] Json to_json(const Challenge& c);
/// Decodes a challenge; the nonce must be 64 lowercase hex digits.
[[nodiscard]] common::Result<Challenge> challenge_from_json(const Json& j);

/// `welcome`: the connection is served. Robot facts (`welcome.robot`) and
/// motion limits (`welcome.limits`) are flattened into this struct; the
/// field comments name the wire key where it differs.
struct Welcome {
  std::int64_t version = 0;         ///< protocol version in use
  std::string server;               ///< daemon name/version, e.g. "obms/0.1.0"
  std::uint64_t client_id = 0;      ///< this connection's number
  Role role = Role::monitor;        ///< as granted
  bool lease = false;               ///< holds the operator lease
  double control_rate_hz = 0.0;     ///< [Hz] control loop rate; telemetry never comes faster
  std::string clock;                ///< "real" or "lockstep"
  std::string hal;                  ///< backend name (sim, fake, serial, ...)
  bool simulated = false;           ///< sim_* requests available
  std::optional<std::string> world; ///< simulated world's name (null otherwise)
  /// The simulated world's start poses, [x m, y m, heading deg] each (wire
  /// "world_starts"; absent without a simulator and from older servers: empty)
  std::vector<std::array<double, 3>> world_starts;
  double deadman_s = 0.0;           ///< [s] deadman timeout
  std::uint64_t max_line_bytes = 0; ///< [bytes] framing limit in force
  std::vector<std::string> modes;   ///< modes this daemon knows
  /// Modes in which `drive` is accepted. Optional on the wire: absent from
  /// servers that do not send it yet (then nullopt, and a client assumes
  /// teleop and autonomous).
  std::optional<std::vector<std::string>> drive_modes;
  /// [s] a stamped drive longer than this on the link is refused as
  /// late_command (section 6; 0 = never). Optional on the wire: absent from
  /// older servers, which do not check.
  std::optional<double> max_command_age_s;
  /// [s] a lease holder from which nothing arrives this long loses the lease
  /// (section 4, "Liveness"; 0 = never). Optional on the wire: absent from
  /// older servers.
  std::optional<double> holder_silence_timeout_s;
  // welcome.robot
  std::size_t sonar_count = 0;                ///< robot.sonar_count
  std::vector<double> sonar_angles_deg;       ///< robot.sonar_angles_deg [deg], one per sonar
  std::vector<double> sonar_min_m;            ///< robot.sonar_min_m [m], one per sonar
  std::vector<double> sonar_max_m;            ///< robot.sonar_max_m [m], one per sonar
  bool has_compass = false;                   ///< robot.has_compass
  double wheel_radius_m = 0.0;                ///< robot.wheel_radius_m [m]
  double wheel_base_m = 0.0;                  ///< robot.wheel_base_m [m]
  double robot_max_wheel_speed_rad_s = 0.0;   ///< robot.max_wheel_speed_rad_s [rad/s]: what the hardware can do
  // welcome.limits
  double max_wheel_speed_rad_s = 0.0;   ///< limits.max_wheel_speed_rad_s [rad/s]: the clip the daemon applies
  double max_wheel_accel_rad_s2 = 0.0;  ///< limits.max_wheel_accel_rad_s2 [rad/s^2] (0 = no slew limit)
  /// The complete message as received (empty when built locally); kept for
  /// fields newer servers add. to_json ignores it.
  Json raw;
  /// Whether `drive` is accepted in `mode`: listed in drive_modes, or, from
  /// a server that does not send drive_modes, teleop or autonomous.
  [[nodiscard]] bool takes_drive(std::string_view mode) const noexcept;
  friend bool operator==(const Welcome&, const Welcome&) = default;
};

/// Encodes `welcome` from the typed fields (`raw` is not used).
[[nodiscard]] Json to_json(const Welcome& w);
/// Decodes `welcome`; errors name the field (e.g. "welcome.robot.wheel_base_m").
[[nodiscard]] common::Result<Welcome> welcome_from_json(const Json& j);

// ---------------------------------------------------------------------------
// Telemetry (sections 8, 11.2, 11.3)

/// A pose on the floor: telemetry's `pose` (the daemon's odometry) and
/// `truth` (ground truth, simulated backends only).
struct PlanarPose {
  double x_m = 0.0;          ///< [m] wire key "x"
  double y_m = 0.0;          ///< [m] wire key "y"
  double heading_deg = 0.0;  ///< [deg]
  friend bool operator==(const PlanarPose&, const PlanarPose&) = default;
};

/// The `replay` object of telemetry during a replay: what the shown
/// sample was when it was recorded.
struct ReplayInfo {
  std::uint64_t session = 0;  ///< session played
  std::uint64_t tick = 0;     ///< recorded tick of the shown sample
  double t_s = 0.0;           ///< [s] recorded control-clock time (wire key "t")
  std::string mode;           ///< recorded mode
  double rate = 0.0;          ///< playback rate, 0 = one sample per tick
  std::uint64_t played = 0;   ///< samples shown or passed
  std::uint64_t samples = 0;  ///< samples in the session
  friend bool operator==(const ReplayInfo&, const ReplayInfo&) = default;
};

/// The `episode` object of telemetry while an episode is open (section 7.2).
struct EpisodeInfo {
  std::uint64_t id = 0;
  std::string kind;                     ///< demonstration, trial, correction, reset
  std::optional<std::uint64_t> parent;  ///< correction: the trial it took over
  std::uint64_t start_tick = 0;
  friend bool operator==(const EpisodeInfo&, const EpisodeInfo&) = default;
};
/// The `battery` object of telemetry and status (PROTOCOL.md section 8,
/// "Battery"): the pack as measured and what the [power] rules make of it.
/// A measured value the sensor did not give is null (nullopt), never 0.
struct BatteryInfo {
  std::string level;                    ///< "ok", "warning", "critical" or "fault"
  std::optional<double> voltage_v;      ///< [V] at the pack terminals
  std::optional<double> current_a;      ///< [A] out of the pack, discharge positive
  std::optional<double> charge;         ///< [1] remaining charge fraction 0..1
  std::optional<double> temperature_c;  ///< [degC] when the sensor measures it
  std::optional<double> average_current_a;  ///< [A] mean over the averaging window
  std::optional<double> remaining_s;    ///< [s] until the critical level at the recent drain
  std::optional<std::string> reason;    ///< why the level is not ok (warning, critical, fault text)
  friend bool operator==(const BatteryInfo&, const BatteryInfo&) = default;
};
/// Encodes the battery object.
[[nodiscard]] Json to_json(const BatteryInfo& b);
/// Decodes the battery object at `key` of `j`; errors name `where`.
[[nodiscard]] common::Result<BatteryInfo> battery_from_json(const Json& j, std::string_view key, std::string_view where);

/// One `telemetry` message.
struct Telemetry {
  double t_s = 0.0;                      ///< [s] control-clock time of the tick (wire key "t")
  std::uint64_t tick = 0;                ///< control tick number
  std::string mode;                      ///< current mode
  bool learning = false;                 ///< learning flag
  std::vector<double> sonar_m;           ///< [m] one per sonar
  double heading_deg = 0.0;              ///< [deg] compass
  double caster_deg = 0.0;               ///< [deg] caster angle
  std::array<double, 2> wheel_cmd_rad_s{};   ///< [rad/s] written to the wheels
  /// [s] control-clock time wheel_cmd_rad_s was first written to the wheels
  /// (wire key "wheel_cmd_t"; absent from older servers and MCAP exports).
  std::optional<double> wheel_cmd_t_s;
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
  std::optional<OperatorInfo> operator_info;  ///< lease holder (wire key "operator")
  bool lockstep = false;                 ///< a client lock-steps the loop
  std::optional<PlanarPose> pose;         ///< odometry: the daemon's own estimate (absent from older servers)
  std::optional<PlanarPose> truth;        ///< ground truth (simulated only; absent otherwise)
  /// The daemon records (it has a database): then `session` is on the wire,
  /// as the open session's id or null. Without a database it is absent,
  /// which is why this is separate from session_id.
  bool has_store = false;
  std::optional<std::uint64_t> session_id;  ///< wire key "session": the open recording session
  std::optional<ReplayInfo> replay;      ///< present only while a logged session is shown
  std::optional<EpisodeInfo> episode;    ///< present only while an episode is open
  std::optional<BatteryInfo> battery;    ///< absent when the robot has no battery sensor (and older servers)
  std::uint64_t dropped = 0;             ///< telemetry this client lost
  friend bool operator==(const Telemetry&, const Telemetry&) = default;
};

/// Encodes a telemetry message (type included).
[[nodiscard]] Json to_json(const Telemetry& t);
/// Decodes a telemetry message; errors name the field.
[[nodiscard]] common::Result<Telemetry> telemetry_from_json(const Json& j);

// ---------------------------------------------------------------------------
// Events (sections 4, 9, 11.2, 11.3): `{"type":"event","event":<kName>,...}`.
// Reasons are strings, not enums: a newer server may add a reason and a
// client must still read the event (section 1). The values sent today are
// listed at each field.

/// Every mode change.
struct ModeEvent {
  static constexpr std::string_view kName = "mode";
  std::string mode;      ///< the new mode
  std::string previous;  ///< the mode left
  std::string reason;    ///< request, bumper, estop_request, board_estop, hal_fault, reset, operator_lost, replay, replay_end, store_fault
  friend bool operator==(const ModeEvent&, const ModeEvent&) = default;
};

/// The operator lease changed (to every client).
struct LeaseEvent {
  static constexpr std::string_view kName = "lease";
  std::optional<OperatorInfo> operator_info;  ///< new holder (wire key "operator"), null = none
  std::string reason;                         ///< granted, released, disconnected, taken_over, timed_out
  friend bool operator==(const LeaseEvent&, const LeaseEvent&) = default;
};

/// To the previous holder only: its lease was taken.
struct LeaseLostEvent {
  static constexpr std::string_view kName = "lease_lost";
  std::string reason;             ///< taken_over, timed_out (this client was silent)
  std::optional<OperatorInfo> by; ///< who took it, or null
  friend bool operator==(const LeaseLostEvent&, const LeaseLostEvent&) = default;
};

/// A HAL fault began.
struct FaultEvent {
  static constexpr std::string_view kName = "fault";
  std::string message;  ///< the HAL's words
  friend bool operator==(const FaultEvent&, const FaultEvent&) = default;
};

/// To the lease holder: the deadman zeroed the wheels.
struct DeadmanEvent {
  static constexpr std::string_view kName = "deadman";
  double t_s = 0.0;  ///< [s] control-clock time of the trip (wire key "t")
  friend bool operator==(const DeadmanEvent&, const DeadmanEvent&) = default;
};

/// The daemon stops; the connection closes next.
struct ShutdownEvent {
  static constexpr std::string_view kName = "shutdown";
  std::string reason;  ///< why (e.g. the signal)
  friend bool operator==(const ShutdownEvent&, const ShutdownEvent&) = default;
};

/// A replay ended.
struct ReplayEndEvent {
  static constexpr std::string_view kName = "replay_end";
  std::uint64_t session = 0;  ///< session that was played
  std::uint64_t played = 0;   ///< samples shown or passed
  std::string reason;         ///< finished, stopped, estop, fault, operator_lost
  friend bool operator==(const ReplayEndEvent&, const ReplayEndEvent&) = default;
};

/// Recording failed (once per failure episode).
struct StoreFaultEvent {
  static constexpr std::string_view kName = "store_fault";
  std::string message;  ///< "<file>: <cause>"
  friend bool operator==(const StoreFaultEvent&, const StoreFaultEvent&) = default;
};

/// Recording works again.
struct StoreOkEvent {
  static constexpr std::string_view kName = "store_ok";
  friend bool operator==(const StoreOkEvent&, const StoreOkEvent&) = default;
};

/// The battery level changed (PROTOCOL.md section 9): once per crossing of
/// a [power] level, to every client.
struct BatteryEvent {
  static constexpr std::string_view kName = "battery";
  BatteryInfo battery;   ///< the battery object as of the change (its level is the new one)
  std::string previous;  ///< the level before
  friend bool operator==(const BatteryEvent&, const BatteryEvent&) = default;
};

/// Recording camera frames into the store stopped (PROTOCOL.md section 9):
/// the frames reached [camera] record_budget_mb. Sent once, to every client;
/// samples and events go on being recorded.
struct CameraRecordingEvent {
  static constexpr std::string_view kName = "camera_recording";
  std::string state = "stopped";  ///< "stopped"
  std::string reason = "budget";  ///< "budget"
  std::uint64_t recorded_bytes = 0;  ///< JPEG bytes of the frames in the file
  std::uint64_t budget_bytes = 0;    ///< the budget
  friend bool operator==(const CameraRecordingEvent&, const CameraRecordingEvent&) = default;
};

/// Any event a server sends.
/// An episode started or ended (PROTOCOL.md sections 7.2 and 9), to every client.
struct EpisodeEvent {
  static constexpr std::string_view kName = "episode";
  std::string action;                     ///< "start" or "end"
  std::uint64_t id = 0;                   ///< episode id
  std::string kind;                       ///< demonstration, trial, correction, reset
  std::optional<std::uint64_t> parent;    ///< correction: the trial it took over
  std::uint64_t start_tick = 0;           ///< first tick
  std::optional<std::uint64_t> end_tick;  ///< last tick ("end" only)
  std::optional<std::string> outcome;     ///< success, failure, aborted ("end" only)
  std::string reason;                     ///< why it ended ('' at "start")
  bool discarded = false;                 ///< its learning was undone
  std::uint32_t units = 0;                ///< network size at that moment
  friend bool operator==(const EpisodeEvent&, const EpisodeEvent&) = default;
};

using ServerEvent = std::variant<ModeEvent, LeaseEvent, LeaseLostEvent, FaultEvent, DeadmanEvent, ShutdownEvent,
                                 ReplayEndEvent, StoreFaultEvent, StoreOkEvent, EpisodeEvent,
                                 BatteryEvent, CameraRecordingEvent>;

/// The wire name ("event" field) of the event held.
[[nodiscard]] std::string_view event_name(const ServerEvent& e) noexcept;
[[nodiscard]] Json to_json(const ModeEvent& e);
[[nodiscard]] Json to_json(const LeaseEvent& e);
[[nodiscard]] Json to_json(const LeaseLostEvent& e);
[[nodiscard]] Json to_json(const FaultEvent& e);
[[nodiscard]] Json to_json(const DeadmanEvent& e);
[[nodiscard]] Json to_json(const ShutdownEvent& e);
[[nodiscard]] Json to_json(const ReplayEndEvent& e);
[[nodiscard]] Json to_json(const EpisodeEvent& e);
[[nodiscard]] Json to_json(const StoreFaultEvent& e);
[[nodiscard]] Json to_json(const StoreOkEvent& e);
[[nodiscard]] Json to_json(const CameraRecordingEvent& e);
[[nodiscard]] Json to_json(const BatteryEvent& e);
/// Encodes whichever event is held.
[[nodiscard]] Json to_json(const ServerEvent& e);
/// Decodes an event message. An event name this library does not know is
/// unknown_type (naming it), so a client can skip newer servers' events;
/// a known event with a bad field is missing_field / bad_field.
[[nodiscard]] common::Result<ServerEvent> event_from_json(const Json& j);

/// A server-pushed `event`, or an `error` line with id null, which the
/// client library also delivers as an event named "error". `body` is the
/// complete message; decode it with event_from_json (events) or
/// error_reply_from_json (name "error").
struct Event {
  std::string name;  ///< the "event" field, or "error"
  Json body;         ///< the complete message
  /// Where it came in the stream of replies and events the server sent this
  /// connection (1, 2, ...): compare with Client::last_reply_seq() to tell an
  /// event sent before a reply from one sent after it.
  std::uint64_t seq = 0;

  /// The server event, typed. unknown_type for an "error" line and for an
  /// event this library does not know (a newer server's), which a client skips.
  [[nodiscard]] common::Result<ServerEvent> decode_event() const;
  /// The error line, typed (name "error" only; unknown_type otherwise).
  [[nodiscard]] common::Result<ErrorReply> decode_error() const;
};

}  // namespace proto
