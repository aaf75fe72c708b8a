#pragma once
// obms-store export --format mcap: one recorded session as an MCAP file with
// the channels and schemas of the live Foxglove bridge (proto/FOXGLOVE.md),
// so a session opens in Foxglove, Lichtblick or PlotJuggler.

#include <cstdint>
#include <map>
#include <string>

#include "common/result.hpp"
#include "store/mcap_writer.hpp"
#include "store/store.hpp"

namespace store_tool {

struct McapExport {
  std::string bytes;                               ///< the file
  std::uint64_t samples = 0;                       ///< samples of the session
  std::uint64_t events = 0;                        ///< events of the session
  std::uint64_t frames = 0;                        ///< camera frames of the session written (both profiles)
  std::map<std::string, std::uint64_t> per_topic;  ///< messages per topic
};

/// Which topics and encodings an export writes.
enum class McapProfile : std::uint8_t {
  foxglove,  ///< the bridge's channels: JSON messages, JSON Schemas (proto/FOXGLOVE.md)
  ros2,      ///< the ROS 2 topics (ros2/README.md): CDR messages, ros2msg schemas, as rosbag2 writes them
};

/// Builds the MCAP file of session `id` in database `db`. Errors as the
/// Reader's ("no_session", "io", "bad_db", ...).
[[nodiscard]] common::Result<McapExport> export_mcap(const std::string& db, store::SessionId id,
                                                     std::size_t chunk_bytes = 1 << 20,
                                                     McapProfile profile = McapProfile::foxglove,
                                                     store::McapCompression compression = store::McapCompression::zstd);

}  // namespace store_tool
