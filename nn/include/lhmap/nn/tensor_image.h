// OpenCV images to LibTorch tensors, in one place.
#pragma once

#include <torch/torch.h>

#include <opencv2/core.hpp>

namespace lhmap::nn {

/// A float image (H x W x C, CV_32F with any channel count) as a C x H x W tensor (a copy).
inline torch::Tensor ImageToChw(const cv::Mat& image) {
  return torch::from_blob(const_cast<float*>(image.ptr<float>()),
                          {image.rows, image.cols, image.channels()}, torch::kFloat)
      .permute({2, 0, 1})
      .clone();
}

}  // namespace lhmap::nn
