#include "common/version.hpp"

#include "obms_version_info.hpp"

namespace common {

std::string_view version() noexcept { return OBMS_VERSION_TEXT; }

std::string_view git_commit() noexcept { return OBMS_GIT_COMMIT_TEXT; }

std::string full_version() {
  std::string v(version());
  if (!git_commit().empty()) {
    v += "+g";
    v += git_commit();
    if (OBMS_GIT_DIRTY) v += ".dirty";
  }
  return v;
}

std::string program_version(std::string_view program) {
  std::string v(program);
  v += '/';
  v += full_version();
  return v;
}

std::string version_line(std::string_view program) {
  std::string line(program);
  line += ' ';
  line += version();
  if (!git_commit().empty()) {
    line += " (git ";
    line += git_commit();
    if (OBMS_GIT_DIRTY) line += ", with uncommitted changes";
    line += ')';
  }
  return line;
}

}  // namespace common
