// A map-relocalization factor for someone else's Ceres pose graph (docs/slam_factor.md).
//
// The user's graph holds a pose block map_from_body per keyframe: 7 doubles [qx qy qz qw tx ty tz]
// (pose_manifold.h), or two blocks q[4] (x, y, z, w) and t[3] as in Ceres' pose_graph_3d example.
// lhmap's measurement is a localization result: cam_from_map and its 6x6 covariance in the tangent
// convention of pose_manifold.h. With body_from_cam the fixed camera extrinsic,
//
//   predicted cam_from_map = body_from_cam^-1 * map_from_body^-1
//   r = S * Minus(predicted, measured),   S^T S = covariance^-1                (6 values)
#pragma once

#include <ceres/ceres.h>

#include "lhmap/core/geometry.h"
#include "lhmap/solver/pose_manifold.h"

namespace lhmap {

/// What the localizer hands a SLAM backend.
struct RelocalizationMeasurement {
  Rigid3d cam_from_map;
  Matrix6d covariance = Matrix6d::Identity();  // tangent convention of pose_manifold.h
};

struct RelocalizationFactorOptions {
  Rigid3d body_from_cam;     // camera extrinsic in the user's body frame
  double huber_scale = 3.0;  // robust by default: Huber on the whitened residual (in sigmas);
                             // 0 disables the robust loss
};

struct RelocalizationError {
  RelocalizationError(const RelocalizationMeasurement& measurement, const Rigid3d& body_from_cam);

  /// One 7-double map_from_body block.
  template <typename T>
  bool operator()(const T* map_from_body, T* residual) const {
    return Evaluate(map_from_body, map_from_body + 4, residual);
  }
  /// Split blocks: q (x, y, z, w) and t.
  template <typename T>
  bool operator()(const T* q, const T* t, T* residual) const {
    return Evaluate(q, t, residual);
  }

  template <typename T>
  bool Evaluate(const T* q, const T* t, T* residual) const {
    const T map_from_body[7] = {q[0], q[1], q[2], q[3], t[0], t[1], t[2]};
    T body_from_map[7], cam_from_map[7], delta[6];
    pose_math::InvertPose(map_from_body, body_from_map);
    T cam_from_body_t[7];
    for (int i = 0; i < 7; ++i) cam_from_body_t[i] = T(cam_from_body[i]);
    pose_math::ComposePoses(cam_from_body_t, body_from_map, cam_from_map);
    pose_math::PoseMinus(cam_from_map, measured_cam_from_map.data(), delta);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * Eigen::Map<const Eigen::Matrix<T, 6, 1>>(delta);
    return true;
  }

  /// Cost function on one 7-double map_from_body block.
  static ceres::CostFunction* Create(const RelocalizationMeasurement& measurement,
                                     const Rigid3d& body_from_cam) {
    return new ceres::AutoDiffCostFunction<RelocalizationError, 6, 7>(
        new RelocalizationError(measurement, body_from_cam));
  }
  /// Cost function on split q[4], t[3] blocks.
  static ceres::CostFunction* CreateForSplitBlocks(const RelocalizationMeasurement& measurement,
                                                   const Rigid3d& body_from_cam) {
    return new ceres::AutoDiffCostFunction<RelocalizationError, 6, 4, 3>(
        new RelocalizationError(measurement, body_from_cam));
  }

  PoseBlock measured_cam_from_map;
  PoseBlock cam_from_body;
  Matrix6d sqrt_information;
};

/// Adds the factor on a 7-double map_from_body block, with the robust loss of `options`, and
/// returns its residual block. The block's manifold is the caller's (PoseManifold or their own).
ceres::ResidualBlockId AddRelocalizationFactor(ceres::Problem* problem, double* map_from_body,
                                               const RelocalizationMeasurement& measurement,
                                               const RelocalizationFactorOptions& options = {});

}  // namespace lhmap
