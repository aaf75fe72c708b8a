#pragma once
// Logging setup: spdlog to the console (stderr), which journald captures when
// obms runs under systemd. Build the logger in main() and pass it down; no
// component creates its own sinks.

#include <string_view>

namespace common {

/// The level names, as messages list them.
inline constexpr std::string_view kLogLevelNames = "trace, debug, info, warn, error, off";

/// True for a level name setup_logging knows (those of kLogLevelNames, and
/// spdlog's spellings "warning", "err", "critical").
[[nodiscard]] bool is_log_level(std::string_view level);

/// Sets spdlog's default logger to a colour-less stderr logger with the given
/// level. Every line's message is passed through common::escape_text
/// (common/text.hpp), so text a peer supplied cannot add lines or terminal
/// control sequences to the log. Level ("trace", "debug", "info", "warn", "error", "off"). Returns false and
/// leaves "info" when the level name is unknown.
bool setup_logging(std::string_view level);

}  // namespace common
