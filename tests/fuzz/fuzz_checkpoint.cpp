// libFuzzer target: the checkpoint reader must turn any file into either a validated
// checkpoint or a CheckpointError. The bytes go through a file because HDF5 reads files.
// Note: libhdf5 itself is not instrumented; a crash inside it is reported like ours.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "analysis/output/checkpoint.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/rheodem_fuzz_checkpoint_" + std::to_string(getpid()) + ".h5";
  if (std::FILE* f = std::fopen(path.c_str(), "wb")) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  try {
    rheodem::read_checkpoint_serial(path);
  } catch (const rheodem::CheckpointError&) {
  }
  return 0;
}
