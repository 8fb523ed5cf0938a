// Camera-frame points to a sparse depth image with a z-buffer and CMRNet's occlusion filter
// (docs/maps.md), the overlay of the paper's qualitative figure, and an alignment score.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lhmap/core/camera.h"

namespace lhmap {

struct ProjectionOptions {
  double min_depth_m = 0.1;  // points closer than this (or behind) are dropped
  double max_depth_m = 1000.0;
  bool occlusion_filter = true;  // CMRNet's visibility filter
  int occlusion_radius_px = 5;   // r: four (r+1)x(r+1) quadrant windows
  double occlusion_threshold = 3.0;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("min_depth_m", min_depth_m);
    v("max_depth_m", max_depth_m);
    v("occlusion_filter", occlusion_filter);
    v("occlusion_radius_px", occlusion_radius_px);
    v("occlusion_threshold", occlusion_threshold);
  }
  void Check() const;
};

/// A projected point cloud. `depth_m` (CV_32F, 0 = empty) holds the camera-frame z of the
/// nearest point per pixel; `index` (CV_32S, -1 = empty) the index of that point in the input, so
/// that a per-pixel network output becomes a 3D-2D correspondence.
struct DepthImage {
  cv::Mat depth_m;
  cv::Mat index;
  PinholeCamera camera;
  /// Pixels that hold a point, in row-major order.
  std::vector<cv::Point> occupied;
};

/// Projects camera-frame points (x right, y down, z forward) with `camera`: a point lands in the
/// pixel whose area contains its projection (round to nearest, pixel centres at integers); the
/// z-buffer keeps the nearest per pixel; then the occlusion filter (if enabled) removes points
/// hidden behind nearer ones. An empty input or no visible point gives an empty, valid image.
/// The result does not depend on the order of the points (of two at one depth on one pixel the
/// one with the smaller x, then y, is kept); only duplicated points' indices do.
/// The projector keeps its image buffers between calls and clears only the pixels it used, so
/// that projecting a few thousand points does not cost a full-image clear.
class DepthProjector {
 public:
  DepthProjector(const PinholeCamera& camera, const ProjectionOptions& options);
  /// The result stays valid until the next call.
  const DepthImage& Project(const std::vector<Eigen::Vector3f>& points_in_cam);

 private:
  // The occlusion filter (occlusion_filter.cc): its buffers and bounds at construction, their
  // used pixels cleared before a projection, and the visibility test after the z-buffer.
  void SetUpOcclusionFilter();
  void ClearOcclusionBuffers();
  void OcclusionFilter(const std::vector<Eigen::Vector3f>& points_in_cam);

  ProjectionOptions options_;
  DepthImage image_;
  std::vector<cv::Point> touched_;      // pixels written by the last call, row-major after it
  std::vector<cv::Point> sort_buffer_;  // SortRowMajor's scratch
  std::vector<int> sort_counts_;
  std::vector<int> hidden_;
  std::vector<std::vector<int>> hidden_blocks_;  // per block of the visibility test
  // For the occlusion filter, per pixel: the kept point's x, y, z and an unused float (four
  // floats, with 4 records before and after, so that 4-wide loads at the image's edges stay
  // inside; only occupied pixels' records are read), and a bit per pixel so that empty parts of
  // windows are skipped a word at a time.
  std::vector<float> records_;
  std::vector<uint64_t> bits_;
  std::vector<uint64_t> span_;  // ORs of r + 1 consecutive rows of bits_
  // The points' ranges |p|, +inf where empty, with r + 4 floats before and after (window rows
  // read 4 at a time may reach r + 3 columns past the image's last pixel).
  std::vector<float> ranges_;
  // A neighbour can only have a positive dot if its range is below nearer_factor_ |v|; one below
  // level_factors_[i] |v| has a dot of at least levels_[i].
  float nearer_factor_ = 0.0f;
  std::vector<float> levels_, level_factors_;
  int words_per_row_ = 0;
};

/// One-shot DepthProjector.
DepthImage ProjectPoints(const std::vector<Eigen::Vector3f>& points_in_cam,
                         const PinholeCamera& camera, const ProjectionOptions& options);

/// KITTI depth-benchmark encoding: uint16, metres * 256, 0 = empty.
cv::Mat EncodeKittiDepth(const cv::Mat& depth_m);
/// Writes EncodeKittiDepth(depth) as a 16-bit PNG, atomically.
void WriteKittiDepthPng(const std::string& path, const cv::Mat& depth_m);

/// The image with the projected depth drawn on top, colour-coded near (red) to far (blue) up to
/// `max_depth_m`, one filled dot per point.
cv::Mat DrawDepthOverlay(const cv::Mat& image_bgr, const DepthImage& depth, double max_depth_m,
                         int dot_radius_px = 1);

struct AlignmentScoreOptions {
  int discontinuity_radius_px = 4;  // half-width of the row window (+-1 row) for depth jumps
  double min_relative_jump = 0.3;   // (z_far - z_near) / z_far that counts as a discontinuity
  double edge_sigma_px = 2.0;       // smoothing of the image's gradient magnitude
};

/// How well the projection's depth discontinuities agree with image edges: the mean, over points
/// in front of a depth jump to a neighbour in the same row (weighted by the relative jump), of the
/// image's edge strength there (smoothed gradient magnitude over its 99th percentile, capped at 1).
/// In [0, 1]; higher is better aligned. 0 when the projection has no discontinuity.
double AlignmentScore(const cv::Mat& image_bgr, const DepthImage& depth,
                      const AlignmentScoreOptions& options = {});

}  // namespace lhmap
