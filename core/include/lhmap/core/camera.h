// Pinhole camera of a rectified image (no distortion). Pixel convention: OpenCV/KITTI, the centre
// of the top-left pixel is (0, 0), u right, v down.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "lhmap/core/geometry.h"

namespace lhmap {

struct PinholeCamera {
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;  // pixels
  int width = 0, height = 0;                      // pixels

  PinholeCamera() = default;
  PinholeCamera(double fx, double fy, double cx, double cy, int width, int height)
      : fx(fx), fy(fy), cx(cx), cy(cy), width(width), height(height) {}

  /// K is the left 3x3 of a rectified projection matrix P = K [I | t]. Throws std::invalid_argument
  /// when K is not of the form [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0 or the size is not
  /// positive.
  static PinholeCamera FromProjectionMatrix(const Matrix3x4d& projection, int width, int height);

  Eigen::Matrix3d K() const;

  /// Pixel of a camera-frame point; only meaningful for z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const {
    return {fx * point_in_cam.x() / point_in_cam.z() + cx,
            fy * point_in_cam.y() / point_in_cam.z() + cy};
  }
  /// Camera-frame point at depth `depth_m` (its z) that projects to `pixel`.
  Eigen::Vector3d BackProject(const Eigen::Vector2d& pixel, double depth_m) const {
    return {(pixel.x() - cx) / fx * depth_m, (pixel.y() - cy) / fy * depth_m, depth_m};
  }
  /// True when the pixel lies inside the image: u in [0, width), v in [0, height) after rounding
  /// down of (pixel + 0.5), i.e. within the pixel areas.
  bool IsInside(const Eigen::Vector2d& pixel) const {
    return pixel.x() >= -0.5 && pixel.y() >= -0.5 && pixel.x() < width - 0.5 &&
           pixel.y() < height - 0.5;
  }

  /// The camera of the sub-image with top-left pixel (x0, y0) and the given size.
  PinholeCamera Cropped(int x0, int y0, int new_width, int new_height) const;
  /// The camera after adding pixels on each side (negative values crop).
  PinholeCamera Padded(int left, int top, int right, int bottom) const;
  /// The camera after resizing the image to new_width x new_height with cv::resize, whose pixel
  /// centres map as u' = (u + 0.5) * sx - 0.5.
  PinholeCamera Resized(int new_width, int new_height) const;
};

/// Crops or zero-pads an image at the bottom and right to exactly width x height, the network input
/// rule of docs/conventions.md; the intrinsics do not change.
cv::Mat PadOrCropBottomRight(const cv::Mat& image, int width, int height);
/// Crop an image and its camera together. The rectangle must lie inside the image.
cv::Mat CropImage(const cv::Mat& image, const PinholeCamera& camera, const cv::Rect& roi,
                  PinholeCamera* cropped_camera);
/// Zero-pad an image and its camera together.
cv::Mat PadImage(const cv::Mat& image, const PinholeCamera& camera, int left, int top, int right,
                 int bottom, PinholeCamera* padded_camera);
/// Resize an image (bilinear; nearest for sparse depth) and its camera together.
cv::Mat ResizeImage(const cv::Mat& image, const PinholeCamera& camera, int new_width,
                    int new_height, bool nearest, PinholeCamera* resized_camera);

}  // namespace lhmap
