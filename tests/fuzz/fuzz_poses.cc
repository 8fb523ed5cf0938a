// libFuzzer target: ReadPosesFile, both formats it tells apart by the first line (KITTI poses and
// CMRNet's LiDAR-SLAM CSV) (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/kitti.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "poses.txt", [](const std::string& p) {
    lhmap::ReadPosesFile(p, lhmap::Rigid3d());
  });
}
