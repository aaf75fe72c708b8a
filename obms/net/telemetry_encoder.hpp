#pragma once
// Telemetry (PROTOCOL.md section 8) from the control loop's Snapshot: the
// typed proto::Telemetry, then its JSON. The server encodes once per tick
// and shares the line between every client with nothing dropped.

#include <optional>
#include <string>

#include "obms/blackboard.hpp"
#include "obms/net/tick_telemetry.hpp"
#include "proto/messages.hpp"

namespace obms {

/// The part of a snapshot a stored sample also keeps (tick_telemetry's input).
/// `mode` points into `snap`, which must outlive the record.
[[nodiscard]] TickRecord tick_record_of(const Snapshot& snap) noexcept;

/// The typed telemetry message of a snapshot (`dropped` left at 0), as
/// every client sees it: TCP, the Foxglove bridge and the MQTT publisher.
/// tick_telemetry (the builder obms-store's MCAP export shares) plus what
/// only the live daemon knows.
/// `with_session`: the daemon records (it has a database), so `session` is
/// sent (null when none is open); a replay in progress fills `replay`.
[[nodiscard]] proto::Telemetry telemetry_of(const Snapshot& snap, std::optional<proto::OperatorInfo> operator_info,
                                            bool with_session);

/// The `battery` object of telemetry and status (PROTOCOL.md section 8);
/// none when the robot has no battery sensor (level absent).
[[nodiscard]] std::optional<proto::BatteryInfo> battery_info_of(const PowerStatus& power);

/// The encoded telemetry line without its closing brace, so that each client's
/// own `"dropped":N}` can be appended.
[[nodiscard]] std::string encode_telemetry_prefix(const proto::Telemetry& telemetry);

}  // namespace obms
