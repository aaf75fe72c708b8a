#include "tools/campaign/proc_stats.hpp"

#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace campaign {

double cpu_seconds(const std::string& stat_path) {
  std::FILE* f = std::fopen(stat_path.c_str(), "r");
  if (f == nullptr) return -1.0;
  char buf[1024];
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  buf[n] = '\0';
  // The command name (field 2) is in parentheses and may hold spaces and
  // parentheses: count fields from the last ')'.
  const char* close = std::strrchr(buf, ')');
  if (close == nullptr) return -1.0;
  // Fields 3..13 are skipped, 14 (utime) and 15 (stime) are clock ticks.
  unsigned long long ut = 0;
  unsigned long long st = 0;
  if (std::sscanf(close + 1, " %*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &ut, &st) != 2) return -1.0;
  return static_cast<double>(ut + st) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

long resident_kb(pid_t pid) {
  const std::string path = pid == 0 ? "/proc/self/statm" : "/proc/" + std::to_string(pid) + "/statm";
  std::FILE* f = std::fopen(path.c_str(), "r");
  if (f == nullptr) return -1;
  long pages_total = 0;
  long pages_resident = 0;
  const int n = std::fscanf(f, "%ld %ld", &pages_total, &pages_resident);
  std::fclose(f);
  return n == 2 ? pages_resident * (::sysconf(_SC_PAGESIZE) / 1024) : -1;
}

}  // namespace campaign
