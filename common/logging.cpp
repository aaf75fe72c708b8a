#include "common/logging.hpp"

#include <spdlog/pattern_formatter.h>
#include <spdlog/sinks/stdout_sinks.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <string>

#include "common/text.hpp"

namespace common {

namespace {

// journald adds its own timestamps; keep the line short and parseable.
constexpr const char* kPattern = "%Y-%m-%dT%H:%M:%S.%e %^%l%$ [%n] %v";

// Log lines often quote what a peer sent (a client's name, a request's
// error, a broker's reply). Escaping here, once for every line, means no
// call site can forget it: a newline in a name cannot forge a second line,
// an ESC sequence cannot reach the terminal that tails the log.
class EscapingFormatter final : public spdlog::formatter {
 public:
  EscapingFormatter() : inner_(std::make_unique<spdlog::pattern_formatter>(kPattern)) {}

  void format(const spdlog::details::log_msg& msg, spdlog::memory_buf_t& dest) override {
    const std::string_view payload(msg.payload.data(), msg.payload.size());
    if (!find_unsafe_character(payload) && payload.find('\\') == std::string_view::npos) {
      inner_->format(msg, dest);
      return;
    }
    const std::string safe = escape_text(payload);
    spdlog::details::log_msg copy = msg;
    copy.payload = spdlog::string_view_t(safe.data(), safe.size());
    inner_->format(copy, dest);
  }

  [[nodiscard]] std::unique_ptr<spdlog::formatter> clone() const override {
    return std::make_unique<EscapingFormatter>();
  }

 private:
  std::unique_ptr<spdlog::formatter> inner_;
};

}  // namespace

bool is_log_level(std::string_view level) {
  return spdlog::level::from_str(std::string(level)) != spdlog::level::off || level == "off";
}

bool setup_logging(std::string_view level) {
  spdlog::drop("obms");  // idempotent: tests and tools may call it twice
  auto logger = spdlog::stderr_logger_mt("obms");
  logger->set_formatter(std::make_unique<EscapingFormatter>());
  spdlog::set_default_logger(logger);
  const bool known = is_log_level(level);
  spdlog::set_level(known ? spdlog::level::from_str(std::string(level)) : spdlog::level::info);
  return known;
}

}  // namespace common
