#include "lhmap/core/network_input.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace lhmap {

cv::Mat ResizeForNetwork(const cv::Mat& image, const PinholeCamera& camera, double scale,
                         PinholeCamera* scaled_camera) {
  if (scale == 1.0) {
    *scaled_camera = camera;
    return image;
  }
  const int w = static_cast<int>(std::lround(camera.width * scale));
  const int h = static_cast<int>(std::lround(camera.height * scale));
  return ResizeImage(image, camera, w, h, false, scaled_camera);
}

cv::Mat NormalizeForNetwork(const cv::Mat& rgb01, int width, int height) {
  cv::Mat rgb = rgb01 - cv::Scalar(0.485, 0.456, 0.406);
  cv::divide(rgb, cv::Scalar(0.229, 0.224, 0.225), rgb);
  return PadOrCropBottomRight(rgb, width, height);
}

cv::Mat BgrToNetworkInput(const cv::Mat& bgr, int width, int height) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  rgb.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  return NormalizeForNetwork(rgb, width, height);
}

}  // namespace lhmap
