#include "lhmap/core/projection.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"
#include "lhmap/core/row_major.h"

namespace lhmap {
namespace {

// Whether a's (x, y) comes before b's, lexicographically.
bool XyBefore(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
}

}  // namespace

void ProjectionOptions::Check() const {
  CheckInRange("min_depth_m", min_depth_m, 1e-6, 1e6);
  CheckInRange("max_depth_m", max_depth_m, min_depth_m, 1e6);
  CheckInRange("occlusion_radius_px", occlusion_radius_px, 1, 50);
  CheckInRange("occlusion_threshold", occlusion_threshold, 0.0, 4.0);
}

DepthProjector::DepthProjector(const PinholeCamera& camera, const ProjectionOptions& options)
    : options_(options) {
  options_.Check();
  if (camera.width <= 0 || camera.height <= 0) {
    throw std::invalid_argument("projection camera size must be positive");
  }
  image_.camera = camera;
  image_.depth_m = cv::Mat::zeros(camera.height, camera.width, CV_32F);
  image_.index = cv::Mat(camera.height, camera.width, CV_32S, cv::Scalar(-1));
  if (options_.occlusion_filter) SetUpOcclusionFilter();
}

const DepthImage& DepthProjector::Project(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() > static_cast<size_t>(std::numeric_limits<int32_t>::max())) {
    throw std::invalid_argument("projection: more than 2^31 - 1 points (" +
                                std::to_string(points.size()) + ")");
  }
  const int w = image_.camera.width, h = image_.camera.height;
  auto* depth = image_.depth_m.ptr<float>();
  auto* index = image_.index.ptr<int32_t>();
  for (const cv::Point& p : touched_) {
    depth[p.y * w + p.x] = 0.0f;
    index[p.y * w + p.x] = -1;
  }
  if (options_.occlusion_filter) ClearOcclusionBuffers();
  touched_.clear();
  const float fx = static_cast<float>(image_.camera.fx), fy = static_cast<float>(image_.camera.fy);
  const float cx = static_cast<float>(image_.camera.cx), cy = static_cast<float>(image_.camera.cy);
  const float min_z = static_cast<float>(options_.min_depth_m);
  const float max_z = static_cast<float>(options_.max_depth_m);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!(p.z() >= min_z && p.z() <= max_z)) continue;  // also drops NaN
    const float inv_z = 1.0f / p.z();
    const float u = fx * p.x() * inv_z + cx, v = fy * p.y() * inv_z + cy;
    if (!(u >= -0.5f && v >= -0.5f && u < w - 0.5f && v < h - 0.5f)) continue;
    const int iu = static_cast<int>(u + 0.5f), iv = static_cast<int>(v + 0.5f);
    const int id = iv * w + iu;
    if (index[id] < 0) {
      touched_.emplace_back(iu, iv);
    } else if (depth[id] < p.z() || (depth[id] == p.z() && !XyBefore(p, points[index[id]]))) {
      continue;  // at equal depth the smaller (x, y) is kept, whatever the points' order
    }
    depth[id] = p.z();
    index[id] = static_cast<int32_t>(i);
  }
  // Row-major, whatever the points' order: FlowCorrespondences thins the occupied pixels in this
  // order, and the occlusion filter visits them in it.
  SortRowMajor(
      w, h, [](const cv::Point& p) { return p.x; }, [](const cv::Point& p) { return p.y; },
      &touched_, &sort_buffer_, &sort_counts_);
  if (options_.occlusion_filter) OcclusionFilter(points);
  image_.occupied.clear();
  for (const cv::Point& p : touched_) {
    if (index[p.y * w + p.x] >= 0) image_.occupied.push_back(p);
  }
  return image_;
}

DepthImage ProjectPoints(const std::vector<Eigen::Vector3f>& points_in_cam,
                         const PinholeCamera& camera, const ProjectionOptions& options) {
  DepthProjector projector(camera, options);
  return projector.Project(points_in_cam);
}

cv::Mat EncodeKittiDepth(const cv::Mat& depth_m) {
  cv::Mat out(depth_m.size(), CV_16U);
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      const float d = depth_m.at<float>(v, u);
      out.at<uint16_t>(v, u) =
          d > 0.0f ? static_cast<uint16_t>(std::clamp(std::lround(d * 256.0f), 1l, 65535l)) : 0;
    }
  }
  return out;
}

void WriteKittiDepthPng(const std::string& path, const cv::Mat& depth_m) {
  WritePng(path, EncodeKittiDepth(depth_m));
}

cv::Mat DrawDepthOverlay(const cv::Mat& image_bgr, const DepthImage& depth, double max_depth_m,
                         int dot_radius_px) {
  cv::Mat out = image_bgr.clone();
  // Near red to far blue, as in the paper's qualitative figure.
  cv::Mat lut(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) lut.at<uchar>(i) = static_cast<uchar>(i);
  cv::Mat colours;
  cv::applyColorMap(lut, colours, cv::COLORMAP_JET);
  for (const cv::Point& p : depth.occupied) {
    const float d = depth.depth_m.at<float>(p);
    const int level = 255 - static_cast<int>(std::clamp(d / max_depth_m, 0.0, 1.0) * 255.0);
    const cv::Vec3b c = colours.at<cv::Vec3b>(0, level);
    cv::circle(out, p, dot_radius_px, cv::Scalar(c[0], c[1], c[2]), cv::FILLED, cv::LINE_8);
  }
  return out;
}

double AlignmentScore(const cv::Mat& image_bgr, const DepthImage& depth,
                      const AlignmentScoreOptions& o) {
  // Edge strength: the grey image's gradient magnitude, smoothed so that the score changes
  // smoothly with the pose, scaled by its 99th percentile into [0, 1].
  cv::Mat gray, gx, gy, magnitude;
  cv::cvtColor(image_bgr, gray, cv::COLOR_BGR2GRAY);
  gray.convertTo(gray, CV_32F, 1.0 / 255.0);
  cv::GaussianBlur(gray, gray, cv::Size(0, 0), 1.0);
  cv::Sobel(gray, gx, CV_32F, 1, 0);
  cv::Sobel(gray, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, magnitude);
  cv::GaussianBlur(magnitude, magnitude, cv::Size(0, 0), o.edge_sigma_px);
  std::vector<float> values(magnitude.begin<float>(), magnitude.end<float>());
  const size_t p99 = values.size() * 99 / 100;
  std::nth_element(values.begin(), values.begin() + p99, values.end());
  const float scale = values.empty() || values[p99] <= 0.0f ? 1.0f : 1.0f / values[p99];

  const int r = o.discontinuity_radius_px, w = depth.depth_m.cols, h = depth.depth_m.rows;
  double sum = 0.0, weight = 0.0, all_sum = 0.0;
  for (const cv::Point& p : depth.occupied) {
    const float z = depth.depth_m.at<float>(p);
    all_sum += std::min(1.0f, magnitude.at<float>(p) * scale);
    // Largest relative depth step to a farther neighbour in the same row (+-1): a surface seen at
    // a grazing angle, like the road, changes depth quickly along columns but not along rows.
    float jump = 0.0f;
    cv::Point far_side = p;
    for (int dy = -1; dy <= 1; ++dy) {
      const int y = p.y + dy;
      if (y < 0 || y >= h) continue;
      const float* row = depth.depth_m.ptr<float>(y);
      for (int dx = -r; dx <= r; ++dx) {
        const int x = p.x + dx;
        if (x < 0 || x >= w || row[x] <= z) continue;
        const float j = (row[x] - z) / row[x];
        if (j > jump) {
          jump = j;
          far_side = cv::Point(x, y);
        }
      }
    }
    if (jump < o.min_relative_jump) continue;
    // The occluding contour lies between the near point and the far one: sample the edge strength
    // half-way, so that neither side of the contour is favoured.
    const cv::Point2f mid(0.5f * (p.x + far_side.x), 0.5f * (p.y + far_side.y));
    cv::Mat sample;
    cv::getRectSubPix(magnitude, cv::Size(1, 1), mid, sample);
    sum += jump * std::min(1.0f, sample.at<float>(0) * scale);
    weight += jump;
  }
  if (weight <= 0.0 || all_sum <= 0.0) return 0.0;
  return (sum / weight) / (all_sum / depth.occupied.size());
}

}  // namespace lhmap
