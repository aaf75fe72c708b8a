// Replays corpus files through the fuzz target without libFuzzer: the test
// that every seed input is handled (and a way to reproduce a crash file).
#include <cstdint>
#include <cstdio>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  int done = 0;
  for (int i = 1; i < argc; ++i) {
    std::FILE* f = std::fopen(argv[i], "rb");
    if (f == nullptr) {
      std::fprintf(stderr, "fuzz_proto_replay: cannot read %s\n", argv[i]);
      return 2;
    }
    std::string data;
    char buf[4096];
    for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) data.append(buf, n);
    std::fclose(f);
    LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(data.data()), data.size());
    ++done;
  }
  std::printf("fuzz_proto_replay: %d inputs handled\n", done);
  return 0;
}
