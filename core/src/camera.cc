#include "lhmap/core/camera.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <stdexcept>

namespace lhmap {

PinholeCamera PinholeCamera::FromProjectionMatrix(const Matrix3x4d& projection, int width,
                                                  int height) {
  const Eigen::Matrix3d k = projection.leftCols<3>();
  const double scale = std::max(std::abs(k(0, 0)), 1.0);
  const double tol = 1e-9 * scale;
  if (!projection.allFinite() || k(0, 0) <= 0.0 || k(1, 1) <= 0.0 || std::abs(k(0, 1)) > tol ||
      std::abs(k(1, 0)) > tol || std::abs(k(2, 0)) > tol || std::abs(k(2, 1)) > tol ||
      std::abs(k(2, 2) - 1.0) > 1e-9) {
    std::ostringstream os;
    os << "projection matrix is not of the rectified form [fx 0 cx; 0 fy cy; 0 0 1], left 3x3 is ["
       << k.row(0) << "; " << k.row(1) << "; " << k.row(2) << "]";
    throw std::invalid_argument(os.str());
  }
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("camera image size must be positive, got " + std::to_string(width) +
                                "x" + std::to_string(height));
  }
  return PinholeCamera(k(0, 0), k(1, 1), k(0, 2), k(1, 2), width, height);
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

PinholeCamera PinholeCamera::Cropped(int x0, int y0, int new_width, int new_height) const {
  return PinholeCamera(fx, fy, cx - x0, cy - y0, new_width, new_height);
}

PinholeCamera PinholeCamera::Padded(int left, int top, int right, int bottom) const {
  return PinholeCamera(fx, fy, cx + left, cy + top, width + left + right, height + top + bottom);
}

PinholeCamera PinholeCamera::Resized(int new_width, int new_height) const {
  const double sx = static_cast<double>(new_width) / width;
  const double sy = static_cast<double>(new_height) / height;
  return PinholeCamera(fx * sx, fy * sy, (cx + 0.5) * sx - 0.5, (cy + 0.5) * sy - 0.5, new_width,
                       new_height);
}

cv::Mat PadOrCropBottomRight(const cv::Mat& image, int width, int height) {
  cv::Mat out = cv::Mat::zeros(height, width, image.type());
  const int w = std::min(width, image.cols);
  const int h = std::min(height, image.rows);
  image(cv::Rect(0, 0, w, h)).copyTo(out(cv::Rect(0, 0, w, h)));
  return out;
}

cv::Mat CropImage(const cv::Mat& image, const PinholeCamera& camera, const cv::Rect& roi,
                  PinholeCamera* cropped_camera) {
  if (roi.x < 0 || roi.y < 0 || roi.width <= 0 || roi.height <= 0 ||
      roi.x + roi.width > image.cols || roi.y + roi.height > image.rows) {
    std::ostringstream os;
    os << "crop rectangle " << roi << " does not lie inside the " << image.cols << "x" << image.rows
       << " image";
    throw std::invalid_argument(os.str());
  }
  *cropped_camera = camera.Cropped(roi.x, roi.y, roi.width, roi.height);
  return image(roi).clone();
}

cv::Mat PadImage(const cv::Mat& image, const PinholeCamera& camera, int left, int top, int right,
                 int bottom, PinholeCamera* padded_camera) {
  if (left < 0 || top < 0 || right < 0 || bottom < 0) {
    throw std::invalid_argument("padding must be non-negative");
  }
  cv::Mat out;
  cv::copyMakeBorder(image, out, top, bottom, left, right, cv::BORDER_CONSTANT, cv::Scalar::all(0));
  *padded_camera = camera.Padded(left, top, right, bottom);
  return out;
}

cv::Mat ResizeImage(const cv::Mat& image, const PinholeCamera& camera, int new_width,
                    int new_height, bool nearest, PinholeCamera* resized_camera) {
  if (new_width <= 0 || new_height <= 0) {
    throw std::invalid_argument("resize target must be positive");
  }
  cv::Mat out;
  cv::resize(image, out, cv::Size(new_width, new_height), 0, 0,
             nearest ? cv::INTER_NEAREST : cv::INTER_LINEAR);
  *resized_camera = camera.Resized(new_width, new_height);
  return out;
}

}  // namespace lhmap
