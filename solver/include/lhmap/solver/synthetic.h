// Synthetic 3D-2D problems: seeded correspondences with known ground truth, for tests, benchmarks
// and users who want to try the refinement without a network.
#pragma once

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

}  // namespace lhmap
