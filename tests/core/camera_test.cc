#include "lhmap/core/camera.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kPixelTol = 1e-9;

PinholeCamera Kitti00Camera2() {
  Matrix3x4d p2;
  p2 << 718.856, 0, 607.1928, 45.38225, 0, 718.856, 185.2157, -0.1130887, 0, 0, 1, 0.003779761;
  return PinholeCamera::FromProjectionMatrix(p2, 1241, 376);
}

TEST(PinholeCamera, FromProjectionMatrix) {
  const PinholeCamera cam = Kitti00Camera2();
  EXPECT_DOUBLE_EQ(cam.fx, 718.856);
  EXPECT_DOUBLE_EQ(cam.fy, 718.856);
  EXPECT_DOUBLE_EQ(cam.cx, 607.1928);
  EXPECT_DOUBLE_EQ(cam.cy, 185.2157);
  EXPECT_EQ(cam.width, 1241);
  EXPECT_EQ(cam.height, 376);
}

TEST(PinholeCamera, RejectsNonRectifiedMatrices) {
  Matrix3x4d p = Matrix3x4d::Zero();
  p(0, 0) = 700;
  p(1, 1) = 700;
  p(2, 2) = 1;
  p(0, 1) = 3.0;  // skew
  EXPECT_THROW(PinholeCamera::FromProjectionMatrix(p, 100, 100), std::invalid_argument);
  p(0, 1) = 0.0;
  EXPECT_NO_THROW(PinholeCamera::FromProjectionMatrix(p, 100, 100));
  EXPECT_THROW(PinholeCamera::FromProjectionMatrix(p, 0, 100), std::invalid_argument);
}

TEST(PinholeCamera, ProjectBackProjectRoundTrip) {
  const PinholeCamera cam = Kitti00Camera2();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1240), v(0, 375), d(0.5, 120);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector2d px(u(rng), v(rng));
    const double depth = d(rng);
    const Eigen::Vector3d p = cam.BackProject(px, depth);
    EXPECT_NEAR(p.z(), depth, 1e-12);
    EXPECT_LT((cam.Project(p) - px).norm(), kPixelTol);
  }
  // Hand-computed: (1, 0.5, 10) m -> (fx/10 + cx, fy/20 + cy).
  const Eigen::Vector2d px = cam.Project({1.0, 0.5, 10.0});
  EXPECT_NEAR(px.x(), 71.8856 + 607.1928, kPixelTol);
  EXPECT_NEAR(px.y(), 35.9428 + 185.2157, kPixelTol);
}

TEST(PinholeCamera, CropAndPadMovePixelsConsistently) {
  const PinholeCamera cam = Kitti00Camera2();
  const Eigen::Vector3d p(2.0, -1.0, 15.0);
  const Eigen::Vector2d px = cam.Project(p);
  const PinholeCamera cropped = cam.Cropped(100, 50, 640, 256);
  EXPECT_LT((cropped.Project(p) - (px - Eigen::Vector2d(100, 50))).norm(), kPixelTol);
  EXPECT_EQ(cropped.width, 640);
  const PinholeCamera padded = cam.Padded(3, 4, 36, 4);
  EXPECT_LT((padded.Project(p) - (px + Eigen::Vector2d(3, 4))).norm(), kPixelTol);
  EXPECT_EQ(padded.width, 1241 + 3 + 36);
  EXPECT_EQ(padded.height, 376 + 8);
}

TEST(PinholeCamera, CropAndPadImagesMatchTheirCameras) {
  const PinholeCamera cam(100, 100, 32, 16, 64, 32);
  cv::Mat image = cv::Mat::zeros(32, 64, CV_8UC1);
  image.at<uint8_t>(10, 20) = 255;  // pixel (u=20, v=10)
  PinholeCamera cropped_cam, padded_cam;
  const cv::Mat cropped = CropImage(image, cam, cv::Rect(5, 2, 40, 20), &cropped_cam);
  EXPECT_EQ(cropped.at<uint8_t>(8, 15), 255);
  EXPECT_DOUBLE_EQ(cropped_cam.cx, 27.0);
  EXPECT_DOUBLE_EQ(cropped_cam.cy, 14.0);
  EXPECT_THROW(CropImage(image, cam, cv::Rect(40, 0, 40, 10), &cropped_cam), std::invalid_argument);
  const cv::Mat padded = PadImage(image, cam, 2, 3, 4, 5, &padded_cam);
  EXPECT_EQ(padded.cols, 70);
  EXPECT_EQ(padded.rows, 40);
  EXPECT_EQ(padded.at<uint8_t>(13, 22), 255);
  EXPECT_DOUBLE_EQ(padded_cam.cx, 34.0);
  const cv::Mat net = PadOrCropBottomRight(image, 80, 24);
  EXPECT_EQ(net.cols, 80);
  EXPECT_EQ(net.rows, 24);
  EXPECT_EQ(net.at<uint8_t>(10, 20), 255);
  EXPECT_EQ(net.at<uint8_t>(10, 70), 0);
}

TEST(PinholeCamera, ResizeMatchesOpenCvPixelCentres) {
  // A horizontal ramp I(u, v) = u resized bilinearly: the value at an interior pixel u' is the
  // source coordinate that u' maps to, which must agree with the resized camera.
  const PinholeCamera cam(500, 500, 100.3, 40.7, 200, 80);
  cv::Mat ramp(80, 200, CV_32FC1);
  for (int v = 0; v < 80; ++v)
    for (int u = 0; u < 200; ++u) ramp.at<float>(v, u) = static_cast<float>(u);
  PinholeCamera small;
  const cv::Mat resized = ResizeImage(ramp, cam, 50, 20, false, &small);
  const Eigen::Vector3d p(0.1, 0.05, 4.0);
  const Eigen::Vector2d px = cam.Project(p), px_small = small.Project(p);
  // Source u of the resized pixel column under cv::resize: (u' + 0.5) * 4 - 0.5.
  EXPECT_NEAR((px_small.x() + 0.5) * 4.0 - 0.5, px.x(), 1e-9);
  const int col = 20;
  EXPECT_NEAR(resized.at<float>(10, col), (col + 0.5) * 4.0 - 0.5, 1e-4);
  EXPECT_NEAR(small.fx, 125.0, 1e-12);
  EXPECT_NEAR(small.cy, (40.7 + 0.5) * 0.25 - 0.5, 1e-12);
}

}  // namespace
}  // namespace lhmap
