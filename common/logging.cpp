#include "common/logging.hpp"

#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <string>

namespace common {

bool is_log_level(std::string_view level) {
  return spdlog::level::from_str(std::string(level)) != spdlog::level::off || level == "off";
}

bool setup_logging(std::string_view level) {
  spdlog::drop("obms");  // idempotent: tests and tools may call it twice
  auto logger = spdlog::stderr_logger_mt("obms");
  // journald adds its own timestamps; keep the line short and parseable.
  logger->set_pattern("%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%n] %v");
  spdlog::set_default_logger(logger);
  const bool known = is_log_level(level);
  spdlog::set_level(known ? spdlog::level::from_str(std::string(level)) : spdlog::level::info);
  return known;
}

}  // namespace common
