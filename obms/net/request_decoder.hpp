#pragma once
// The io thread's half of a request: JSON in, a typed Command out
// (obms/control/commands.hpp), or an error naming the bad field. Everything
// that can be checked without the daemon's state is checked here, so the
// control thread never parses JSON and never sees a malformed request.

#include <cstdint>
#include <optional>
#include <string>
#include <variant>

#include "common/result.hpp"
#include "obms/control/commands.hpp"
#include "proto/codec.hpp"

namespace obms {

/// What the decoder knows about the sender.
struct DecodeContext {
  std::string client_name;  ///< the name it gave in hello (session_start's default operator)
};

/// Decodes one request line's body (`type` is its request type) into a
/// Command. Errors carry PROTOCOL.md's codes (bad_field, missing_field,
/// unknown_type) and name the field.
[[nodiscard]] common::Result<Command> decode_command(std::string_view type, const proto::Json& body,
                                                     const DecodeContext& context);

// The requests the io thread answers itself (the request table's Answerer
// io: obms/control/request_table.hpp), decoded like the control thread's.
struct PingRequest {
  static constexpr const char* kType = "ping";
  std::optional<double> sent_ms;  ///< [ms] the client's clock when sent (PROTOCOL.md section 6)
};
struct StatusRequest {
  static constexpr const char* kType = "status";
};
struct SubscribeRequest {
  static constexpr const char* kType = "subscribe";
  double rate_hz = 0.0;  ///< [Hz] 0 = no telemetry
};
/// drive: wheel speeds, or a body velocity the server turns into them.
struct DriveRequest {
  static constexpr const char* kType = "drive";
  /// Each velocity field is within +-kFieldMax (its own unit): beyond any
  /// robot, so a number out of it is a client bug; within it, the motion
  /// limits clip the wheel speeds (PROTOCOL.md section 7).
  static constexpr double kFieldMax = 1000.0;
  std::uint64_t seq = 0;
  bool body = false;               ///< linear_m_s/angular_rad_s given instead of left/right
  double left_rad_s = 0.0;         ///< or linear_m_s when `body`
  double right_rad_s = 0.0;        ///< or angular_rad_s when `body`
  std::optional<double> sent_ms;   ///< [ms] the client's clock when sent
};
struct ReleaseRequest {
  static constexpr const char* kType = "release";
};
struct StepRequest {
  static constexpr const char* kType = "step";
  std::uint64_t tick = 0;
};
using IoRequest =
    std::variant<PingRequest, StatusRequest, SubscribeRequest, DriveRequest, ReleaseRequest, StepRequest>;

/// Decodes an io-answered request (ping, status, subscribe, drive, release,
/// step). Errors as decode_command's.
[[nodiscard]] common::Result<IoRequest> decode_io_request(std::string_view type, const proto::Json& body);

/// Model file names: a file inside [model] dir, nothing that walks out of it
/// (letters, digits, '.', '_', '-', not starting with '.', at most 128 bytes).
[[nodiscard]] bool valid_model_name(std::string_view name) noexcept;

}  // namespace obms
