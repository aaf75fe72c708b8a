#pragma once
// A secret kept in a file that only its owner may read (a broker password):
// obms's [mqtt] password_file and rcss's --password-file read it the same way.

#include <string>
#include <string_view>

#include "common/result.hpp"

namespace common {

/// The file's first line, trailing whitespace stripped. Refused (error
/// `code`) when group or others may read it, when it cannot be read or is
/// empty; messages start with `what` (the setting or flag) and name the file.
[[nodiscard]] Result<std::string> read_private_file(const std::string& path, std::string_view what, const char* code);

}  // namespace common
