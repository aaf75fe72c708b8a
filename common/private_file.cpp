#include "common/private_file.hpp"

#include <sys/stat.h>

#include <fstream>

namespace common {

Result<std::string> read_private_file(const std::string& path, std::string_view what, const char* code) {
  const std::string key(what);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return fail(code, key + ": cannot read " + path);
  if ((st.st_mode & (S_IRGRP | S_IROTH)) != 0) {
    return fail(code, key + ": " + path + " is readable by others (mode " + std::to_string((st.st_mode >> 6) & 7) +
                          std::to_string((st.st_mode >> 3) & 7) + std::to_string(st.st_mode & 7) + "); chmod 600 it");
  }
  std::ifstream in(path);
  if (!in) return fail(code, key + ": cannot read " + path);
  std::string s;
  std::getline(in, s);
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  if (s.empty()) return fail(code, key + ": " + path + " is empty");
  return s;
}

}  // namespace common
