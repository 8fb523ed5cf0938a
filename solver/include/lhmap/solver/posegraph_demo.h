// A pose graph with drifting odometry and intermittent lhmap relocalization factors: what a SLAM
// backend gains from lhmap (`lhmap posegraph-demo`, docs/slam_factor.md).
#pragma once

#include <cstdint>
#include <vector>

#include "lhmap/core/geometry.h"

namespace lhmap {

struct PoseGraphDemoOptions {
  int num_poses = 400;                  // keyframes along a closed rectangular drive
  double step_m = 1.0;                  // distance between keyframes
  double odometry_sigma_m = 0.02;       // per-step translation noise
  double odometry_sigma_deg = 0.1;      // per-step rotation noise
  double odometry_yaw_bias_deg = 0.05;  // systematic yaw drift per step
  int relocalization_every = 20;        // a relocalization factor every N keyframes (0: none)
  double relocalization_sigma_m = 0.2;
  double relocalization_sigma_deg = 1.0;
  double relocalization_outlier_rate = 0.05;  // fraction of relocalizations that are 5-10 m off
  double huber_scale = 3.0;                   // robust loss of the relocalization factor, in sigmas
  int max_iterations = 100;
  std::uint64_t seed = 1;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("num_poses", num_poses);
    v("step_m", step_m);
    v("odometry_sigma_m", odometry_sigma_m);
    v("odometry_sigma_deg", odometry_sigma_deg);
    v("odometry_yaw_bias_deg", odometry_yaw_bias_deg);
    v("relocalization_every", relocalization_every);
    v("relocalization_sigma_m", relocalization_sigma_m);
    v("relocalization_sigma_deg", relocalization_sigma_deg);
    v("relocalization_outlier_rate", relocalization_outlier_rate);
    v("huber_scale", huber_scale);
    v("max_iterations", max_iterations);
    v("seed", seed);
  }
  void Check() const;
};

struct PoseGraphDemoResult {
  std::vector<Rigid3d> gt_map_from_body, odometry_map_from_body, optimized_map_from_body;
  int num_relocalizations = 0;
  int num_outliers = 0;
  double ate_odometry_m = 0.0;   // RMSE of body positions, dead reckoning
  double ate_optimized_m = 0.0;  // RMSE after the pose graph
  int iterations = 0;
  double solve_time_s = 0.0;
  bool converged = false;
};

/// Simulates the drive, builds the graph (odometry + relocalization factors, first pose fixed),
/// solves it with SPARSE_NORMAL_CHOLESKY (SuiteSparse) and returns the errors.
PoseGraphDemoResult RunPoseGraphDemo(const PoseGraphDemoOptions& options);

/// Root-mean-square distance between corresponding positions (no alignment).
double AbsoluteTrajectoryError(const std::vector<Rigid3d>& estimate,
                               const std::vector<Rigid3d>& ground_truth);

}  // namespace lhmap
