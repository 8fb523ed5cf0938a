// libFuzzer target: ReadPcd (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/point_map.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "pcd.pcd",
                                 [](const std::string& p) { lhmap::ReadPcd(p); });
}
