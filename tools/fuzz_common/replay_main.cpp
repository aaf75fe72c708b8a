// Runs LLVMFuzzerTestOneInput over every file given (or every file in the
// directories given), without libFuzzer, so a fuzz target's corpus is also a
// regression test that g++ builds in the normal tree (ctest runs it). Shared
// by every fuzz target (fuzz_proto, fuzz-board and the file-format ones);
// a failed invariant aborts, which ctest reports as a failure.
// Exit status 0 = every input passed.
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace {
int run_file(const char* self, const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "%s: cannot read %s\n", self, p.c_str());
    return 1;
  }
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  const char* self = argc > 0 ? argv[0] : "fuzz-replay";
  int inputs = 0;
  int failures = 0;
  for (int i = 1; i < argc; ++i) {
    const std::filesystem::path arg(argv[i]);
    std::error_code ec;
    if (std::filesystem::is_directory(arg, ec)) {
      for (const auto& e : std::filesystem::directory_iterator(arg)) {
        if (!e.is_regular_file()) continue;
        failures += run_file(self, e.path());
        ++inputs;
      }
    } else {
      failures += run_file(self, arg);
      ++inputs;
    }
  }
  // An empty corpus would make the ctest pass without testing anything.
  if (inputs == 0) {
    std::fprintf(stderr, "%s: no inputs (give corpus files or directories)\n", self);
    return 2;
  }
  std::printf("%s: %d inputs, %d unreadable\n", self, inputs, failures);
  return failures == 0 ? 0 : 1;
}
