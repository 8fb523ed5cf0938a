#include "lhmap/core/image_io.h"

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "lhmap/core/io.h"

namespace lhmap {

void WritePng(const std::string& path, const cv::Mat& image) {
  std::vector<uchar> png;
  if (image.empty() || !cv::imencode(".png", image, png)) {
    throw FileError(path + ": PNG encoding failed");
  }
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(png.data()), static_cast<std::streamsize>(png.size()));
    out.close();
    if (!out) throw FileError(path + ": write failed");
  });
}

}  // namespace lhmap
