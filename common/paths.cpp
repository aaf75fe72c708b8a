#include "common/paths.hpp"

#include <filesystem>
#include <system_error>

namespace common {

namespace fs = std::filesystem;

std::string config_dir(const std::string& config_file) {
  std::error_code ec;
  fs::path p = fs::absolute(fs::path(config_file), ec);
  if (ec) p = fs::path(config_file);
  return p.lexically_normal().parent_path().string();
}

std::string resolve_path(const std::string& base_dir, const std::string& path) {
  if (base_dir.empty() || path.empty() || path.front() == '/' || path.front() == '~') return path;
  return (fs::path(base_dir) / path).lexically_normal().string();
}

}  // namespace common
