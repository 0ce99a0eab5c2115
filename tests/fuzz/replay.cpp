// Replays a fuzz corpus in the normal build (ctest): every file of the directories given on the
// command line goes through the fuzz target's entry point, LLVMFuzzerTestOneInput, linked from
// the same fuzz_*.cpp that the libFuzzer build uses. The target lets only its own error type
// pass; anything else that escapes (another exception) fails here naming the file, and a crash
// fails the ctest run. An empty or missing corpus fails too: nothing would have been checked.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
  long replayed = 0, failed = 0;
  for (int a = 1; a < argc; ++a) {
    if (!std::filesystem::is_directory(argv[a])) {
      std::fprintf(stderr, "corpus directory '%s' not found\n", argv[a]);
      return 1;
    }
    for (const auto& entry : std::filesystem::directory_iterator(argv[a])) {
      if (!entry.is_regular_file()) continue;
      std::ifstream in(entry.path(), std::ios::binary);
      const std::vector<char> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
      try {
        LLVMFuzzerTestOneInput(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
      } catch (const std::exception& e) {
        std::fprintf(stderr, "%s: escaped the reader's error type: %s\n", entry.path().c_str(), e.what());
        ++failed;
      }
      ++replayed;
    }
  }
  std::printf("replayed %ld corpus files, %ld failed\n", replayed, failed);
  return failed == 0 && replayed > 0 ? 0 : 1;
}
