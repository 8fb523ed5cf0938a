// Image files lhmap writes.
#pragma once

#include <opencv2/core.hpp>
#include <string>

namespace lhmap {

/// Encodes `image` as PNG (8- or 16-bit, 1 or 3 channels) and writes it atomically; throws
/// FileError naming the path.
void WritePng(const std::string& path, const cv::Mat& image);

}  // namespace lhmap
