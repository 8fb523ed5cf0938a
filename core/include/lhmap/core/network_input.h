// A camera image prepared as the networks' input (docs/network.md, "Inputs"): resized to the
// network's scale, RGB in [0, 1], ImageNet-normalised, padded or cropped to the input size. Used by
// training and by the localizer alike, so that both see the same input.
#pragma once

#include <opencv2/core.hpp>

#include "lhmap/core/camera.h"

namespace lhmap {

/// The image and its camera at the network's scale (bilinear resize; unchanged for scale 1).
cv::Mat ResizeForNetwork(const cv::Mat& image, const PinholeCamera& camera, double scale,
                         PinholeCamera* scaled_camera);
/// The network's image input from an RGB CV_32FC3 image in [0, 1]: ImageNet-normalised, then
/// zero-padded (or cropped) at the bottom and right to width x height.
cv::Mat NormalizeForNetwork(const cv::Mat& rgb01, int width, int height);
/// The same from a CV_8UC3 BGR image (what the localizer gets).
cv::Mat BgrToNetworkInput(const cv::Mat& bgr, int width, int height);

}  // namespace lhmap
