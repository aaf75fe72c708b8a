#pragma once
// The build's version: project()'s VERSION in CMakeLists.txt and, when built
// from a git checkout, the commit (and whether tracked files had changes).
// Only common/version.cpp sees the generated header, so a new commit
// recompiles that one file.

#include <string>
#include <string_view>

namespace common {

/// project()'s version, e.g. "0.1.0".
[[nodiscard]] std::string_view version() noexcept;
/// The commit the build came from, 12 hex digits; "" when not built from a
/// git checkout (a source tarball).
[[nodiscard]] std::string_view git_commit() noexcept;
/// "0.1.0", "0.1.0+g1a2b3c4d5e6f" or "0.1.0+g1a2b3c4d5e6f.dirty": the
/// version as obms tells clients (welcome.server, status.server).
[[nodiscard]] std::string full_version();
/// "PROGRAM/full_version()", e.g. "obms/0.1.0+g1a2b3c4d5e6f": welcome.server
/// and status.server (PROTOCOL.md section 3).
[[nodiscard]] std::string program_version(std::string_view program);
/// What `PROGRAM --version` prints: "obms 0.1.0 (git 1a2b3c4d5e6f)".
[[nodiscard]] std::string version_line(std::string_view program);

}  // namespace common
