#pragma once
// Paths written in a config file are relative to that file's directory, not
// to the working directory of whoever starts the program: a config copied
// with its worlds and tokens to another place keeps working, and the same
// file works under systemd (working directory /) and from a shell.

#include <string>

namespace common {

/// The absolute directory holding `config_file` (made absolute against the
/// working directory at the time of the call).
[[nodiscard]] std::string config_dir(const std::string& config_file);

/// `path` as written in a config file whose directory is `base_dir`: an empty
/// path, an absolute one and one starting with "~" (expanded later from
/// $HOME) are returned unchanged, as is every path when `base_dir` is empty
/// (text parsed without a file); any other is joined to `base_dir`.
[[nodiscard]] std::string resolve_path(const std::string& base_dir, const std::string& path);

}  // namespace common
