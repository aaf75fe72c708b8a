// A slow disk for benchmarks, without touching the code under test: preloaded
// (LD_PRELOAD), it makes every fsync/fdatasync of the process wait
// OBMS_SLOW_FSYNC_MS milliseconds (default 200) before doing the real call,
// as a busy SD card or a network filesystem would.
//   LD_PRELOAD=build/lib/libobms_slow_fsync.so build/bin/bench_obms --save-units 3000
#include <dlfcn.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <thread>

namespace {

void wait_like_a_slow_disk() {
  const char* ms = std::getenv("OBMS_SLOW_FSYNC_MS");
  std::this_thread::sleep_for(std::chrono::milliseconds(ms != nullptr ? std::atoi(ms) : 200));
}

template <class F>
F real(const char* name) {
  return reinterpret_cast<F>(dlsym(RTLD_NEXT, name));
}

}  // namespace

extern "C" int fsync(int fd) {
  static const auto next = real<int (*)(int)>("fsync");
  wait_like_a_slow_disk();
  return next(fd);
}

extern "C" int fdatasync(int fd) {
  static const auto next = real<int (*)(int)>("fdatasync");
  wait_like_a_slow_disk();
  return next(fd);
}
