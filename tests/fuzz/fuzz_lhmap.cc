// libFuzzer target: ReadLHMap (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/lhmap_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "lhmap.lhmap",
                                 [](const std::string& p) { lhmap::ReadLHMap(p); });
}
