// libFuzzer target: ReadCheckpointFile, the checkpoint header and checksum that are verified before
// LibTorch reads the payload (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/checkpoint_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "header.ckpt", [](const std::string& p) {
    std::string payload;
    lhmap::ReadCheckpointFile(p, &payload);
  });
}
