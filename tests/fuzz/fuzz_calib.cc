// libFuzzer target: ReadKittiCalibration (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/kitti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "calib.txt",
                                 [](const std::string& p) { lhmap::ReadKittiCalibration(p); });
}
