#pragma once
// Secrets kept in files that only their owner may read or write (tokens,
// broker passwords, TLS private keys). Every reader of a secret in obms and
// rcss goes through check_private_file, so they all refuse the same modes
// with the same words.

#include <string>
#include <string_view>

#include "common/result.hpp"

namespace common {

/// Ok when `path` exists and neither group nor others may read or write it
/// (execute bits are ignored). Otherwise error `code` with a message that
/// starts with `what` (the setting or flag) and names the file; a file open
/// to others also gives its mode and the fix, e.g.
/// "auth.control_token_file: /etc/obms/token is readable by group or others (mode 0644); run: chmod 600 /etc/obms/token".
[[nodiscard]] Result<void> check_private_file(const std::string& path, std::string_view what, const char* code);

/// The file's first line, trailing whitespace stripped, after
/// check_private_file. Also refused (error `code`) when it cannot be read
/// or is empty; messages start with `what` and name the file.
[[nodiscard]] Result<std::string> read_private_file(const std::string& path, std::string_view what, const char* code);

}  // namespace common
