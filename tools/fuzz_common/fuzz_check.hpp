#pragma once
// The oracle of the file-format fuzz targets: a violated invariant prints
// what was violated and aborts, which libFuzzer reports as a crash (keeping
// the input) and the replay test as a failed test.
#include <cstdio>
#include <cstdlib>
#include <string_view>

namespace fuzz {

inline void require(bool ok, std::string_view what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant violated: %.*s\n", static_cast<int>(what.size()), what.data());
  std::abort();
}

/// Error messages must name their source first ("<source>: ..."), so a user
/// can tell which file is wrong.
inline bool names_source(std::string_view message, std::string_view source) {
  return message.size() > source.size() && message.substr(0, source.size()) == source &&
         (message[source.size()] == ':');
}

}  // namespace fuzz
