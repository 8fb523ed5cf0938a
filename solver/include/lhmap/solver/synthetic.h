// Synthetic 3D-2D problems: seeded correspondences with known ground truth, for tests, benchmarks
// and users who want to try the refinement without a network.
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/solver/refine.h"

namespace lhmap {

struct SyntheticProblem {
  PinholeCamera camera;
  Rigid3d gt_cam_from_map;
  std::vector<Correspondence> correspondences;
  std::vector<bool> is_outlier;
};

/// `num_points` map points seen by a KITTI-like camera (1241x376) at depths 5-60 m, their true
/// pixels plus Gaussian noise of `noise_px`, and a fraction of outliers with uniformly random
/// target pixels. Outliers get weight `outlier_weight`, inliers weight 1.
SyntheticProblem MakeSyntheticProblem(std::mt19937_64& rng, int num_points, double noise_px,
                                      double outlier_rate, double outlier_weight = 1.0);

/// A start pose within +-max_t metres and +-max_r degrees (uniform per axis, Euler XYZ in the
/// camera frame) of gt, applied on the left (in the camera frame).
Rigid3d PerturbPose(std::mt19937_64& rng, const Rigid3d& gt_cam_from_map, double max_t_m,
                    double max_r_deg);

/// A scene for edge alignment (edge_align.h): a road with painted lines 1.6 m below the camera up
/// to a wall of painted panels 25 m ahead (a point in every 0.1 m cell, jittered within it; LiDAR
/// intensity 0.5 on paint and 0.1 elsewhere), a patch of random intensities 5 m behind the wall
/// (hidden at the truth), and the grey image ray-cast from the same geometry at the true pose
/// (4x4 rays per pixel).
struct SyntheticEdgeScene {
  PinholeCamera camera;
  Rigid3d gt_cam_from_map;
  std::vector<Eigen::Vector3f> points;  // map frame
  std::vector<float> intensity;
  size_t hidden_begin = 0;  // the points behind the wall: [hidden_begin, size)
  cv::Mat grey;             // CV_8UC1
};
SyntheticEdgeScene MakeSyntheticEdgeScene(const PinholeCamera& camera, uint64_t seed);

}  // namespace lhmap
