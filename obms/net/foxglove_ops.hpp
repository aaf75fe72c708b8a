#pragma once
// What a Foxglove client's text frame asks for (proto/FOXGLOVE.md,
// "subscribe / unsubscribe" and "status"): a pure function of the frame and
// the advertised channels, so the bridge's session only applies the result
// and libFuzzer (tools/fuzz_foxglove) can drive it without a socket.

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "obms/net/foxglove_channels.hpp"

namespace obms::foxglove {

/// A status message to send back: level 0 info, 1 warning, 2 error.
struct StatusReply {
  int level = 2;
  std::string message;
};

/// The parsed operation. Good entries take effect, each bad one has a status.
struct ClientOp {
  std::vector<std::pair<std::uint32_t, Channel>> subscribe;  ///< (subscription id, advertised channel)
  std::vector<std::uint32_t> unsubscribe;                    ///< subscription ids (unknown ones are the caller's to report)
  std::vector<StatusReply> statuses;
  bool estop = false;  ///< `{"op":"obms.estop"}` while the bridge offers it: stop the robot as a monitor's estop would
};

/// Parses one text frame against the advertised channels. `estop_offered`:
/// the bridge offers the e-stop (proto/FOXGLOVE.md, "The e-stop"), so
/// `obms.estop` is accepted; otherwise it gets an error status saying why.
/// Never throws.
[[nodiscard]] ClientOp parse_client_text(std::string_view text, const std::vector<ChannelSpec>& channels,
                                         bool estop_offered = false);

/// The status a binary client frame gets (this server takes no client data).
[[nodiscard]] StatusReply binary_frame_status();

/// A status message's JSON text.
[[nodiscard]] std::string status_text(const StatusReply& status);

}  // namespace obms::foxglove
