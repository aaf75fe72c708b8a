#include "common/private_file.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>

namespace common {

Result<void> check_private_file(const std::string& path, std::string_view what, const char* code) {
  const std::string key(what);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return fail(code, key + ": cannot read " + path + ": " + std::strerror(errno));
  // Write access matters too: whoever can rewrite a token can let themselves in.
  constexpr mode_t kOpen = S_IRGRP | S_IWGRP | S_IROTH | S_IWOTH;
  if ((st.st_mode & kOpen) == 0) return {};
  char mode[8];
  std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
  const char* how = (st.st_mode & (S_IRGRP | S_IROTH)) != 0 ? "readable" : "writable";
  return fail(code, key + ": " + path + " is " + how + " by group or others (mode " + mode + "); run: chmod 600 " + path);
}

Result<std::string> read_private_file(const std::string& path, std::string_view what, const char* code) {
  COMMON_TRY(check_private_file(path, what, code));
  const std::string key(what);
  std::ifstream in(path);
  if (!in) return fail(code, key + ": cannot read " + path);
  std::string s;
  std::getline(in, s);
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  if (s.empty()) return fail(code, key + ": " + path + " is empty");
  return s;
}

}  // namespace common
