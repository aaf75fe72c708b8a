#pragma once
// The one builder of a tick's telemetry (PROTOCOL.md section 8) from what a
// tick leaves behind, shared by the live daemon (obms/net/telemetry_encoder,
// from the Snapshot) and obms-store's MCAP export (from a stored sample), so
// that a recorded session shows in Foxglove what a live client saw.
// TickRecord is the part a Snapshot and a store::Sample both have; the
// daemon adds what only it knows (fault message, deadman, lease, ...).

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "common/clock.hpp"
#include "hal/robot.hpp"
#include "obms/control/safety_state.hpp"
#include "proto/messages.hpp"
#include "store/sample.hpp"

namespace obms {

/// The fields of one tick that both a live Snapshot and a stored sample keep.
struct TickRecord {
  std::uint64_t tick = 0;                 ///< control tick number
  common::Duration t{0};                  ///< [ns] control-clock time of the tick
  std::string_view mode;                  ///< the state's wire name (a mode, estop or fault); not owned
  SafetyState safety = SafetyState::normal;  ///< the safety state in force
  bool learning = false;                  ///< telemetry `learning` (a sample: trained on this tick)
  hal::SensorFrame frame;                 ///< the frame read this tick
  std::optional<hal::Pose2D> pose;        ///< odometry, once a frame was read
  hal::WheelCommand wheel_cmd;            ///< [rad/s] written to the wheels
  std::optional<hal::WheelCommand> operator_cmd;  ///< [rad/s] operator command in force
  std::optional<std::array<double, 2>> learner_out_rad_s;  ///< [rad/s] network output, when evaluated
  std::uint32_t units = 0;                ///< network size
};

/// The record of a stored sample. A sample keeps its state's wire name only,
/// so the safety state is read back from it (safety_of_state_name). `mode`
/// points into `s`, which must outlive the record.
[[nodiscard]] TickRecord tick_record_of(const store::Sample& s) noexcept;

/// The telemetry of a tick: every field TickRecord holds; the others (fault,
/// deadman, neutral_required, intervention, seq, operator, lockstep,
/// session, replay, perturb_rad_s, dropped) at their defaults.
/// `estop` is true when the board cut power or the daemon is in estop.
[[nodiscard]] proto::Telemetry tick_telemetry(const TickRecord& r);

}  // namespace obms
