// Ceres residuals of lhmap, each a small functor in the style of Ceres' examples. Pose blocks are
// the 7-double blocks of pose_manifold.h.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>

#include "lhmap/core/camera.h"
#include "lhmap/solver/pose_manifold.h"

namespace lhmap {

/// Smallest camera-frame depth (m) at which a point counts as in front of the camera.
constexpr double kMinPointDepthM = 1e-3;

/// Reprojection of a map point onto a target pixel (the network's p_i + f_i):
///
///   X_c = cam_from_map * X_map,   r = (pi_K(X_c) - target_px) / sigma_px      (2 values)
///
/// Behind-the-camera rule: for z(X_c) < kMinPointDepthM the evaluation fails (returns false), so
/// Ceres rejects the step that put the point there; RefinePose drops points that are behind the
/// camera at the initial estimate before solving. Weights and robust losses are applied by the
/// caller (ceres::ScaledLoss), so that the robust threshold stays in pixels.
struct ReprojectionError {
  ReprojectionError(const Eigen::Vector3d& point_in_map, const Eigen::Vector2d& target_px,
                    const PinholeCamera& camera, double sigma_px)
      : point_in_map(point_in_map),
        target_px(target_px),
        fx(camera.fx),
        fy(camera.fy),
        cx(camera.cx),
        cy(camera.cy),
        inv_sigma(1.0 / sigma_px) {}

  template <typename T>
  bool operator()(const T* cam_from_map, T* residual) const {
    T p[3];
    pose_math::TransformPoint(cam_from_map, point_in_map.data(), p);
    if (p[2] < T(kMinPointDepthM)) return false;
    residual[0] = (T(fx) * p[0] / p[2] + T(cx) - T(target_px.x())) * T(inv_sigma);
    residual[1] = (T(fy) * p[1] / p[2] + T(cy) - T(target_px.y())) * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& point_in_map,
                                     const Eigen::Vector2d& target_px, const PinholeCamera& camera,
                                     double sigma_px) {
    return new ceres::AutoDiffCostFunction<ReprojectionError, 2, 7>(
        new ReprojectionError(point_in_map, target_px, camera, sigma_px));
  }

  Eigen::Vector3d point_in_map;
  Eigen::Vector2d target_px;
  double fx, fy, cx, cy, inv_sigma;
};

/// A prior on a pose block, whitened by a square-root information matrix S (6x6, tangent order of
/// pose_manifold.h):   r = S * Minus(x, prior)      (6 values)
struct PosePriorError {
  PosePriorError(const Rigid3d& prior, const Matrix6d& sqrt_information)
      : prior(ToPoseBlock(prior)), sqrt_information(sqrt_information) {}

  template <typename T>
  bool operator()(const T* x, T* residual) const {
    T delta[6];
    pose_math::PoseMinus(x, prior.data(), delta);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * Eigen::Map<const Eigen::Matrix<T, 6, 1>>(delta);
    return true;
  }

  static ceres::CostFunction* Create(const Rigid3d& prior, const Matrix6d& sqrt_information) {
    return new ceres::AutoDiffCostFunction<PosePriorError, 6, 7>(
        new PosePriorError(prior, sqrt_information));
  }

  PoseBlock prior;
  Matrix6d sqrt_information;
};

/// Relative-pose (odometry) factor between two map_from_body blocks i and j, measurement
/// body_i_from_body_j:  r = S * Minus(map_from_body_i^-1 * map_from_body_j, measurement)
struct RelativePoseError {
  RelativePoseError(const Rigid3d& bi_from_bj, const Matrix6d& sqrt_information)
      : measured(ToPoseBlock(bi_from_bj)), sqrt_information(sqrt_information) {}

  template <typename T>
  bool operator()(const T* map_from_bi, const T* map_from_bj, T* residual) const {
    T bi_from_map[7], bi_from_bj[7], delta[6];
    pose_math::InvertPose(map_from_bi, bi_from_map);
    pose_math::ComposePoses(bi_from_map, map_from_bj, bi_from_bj);
    pose_math::PoseMinus(bi_from_bj, measured.data(), delta);
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residual);
    r = sqrt_information.cast<T>() * Eigen::Map<const Eigen::Matrix<T, 6, 1>>(delta);
    return true;
  }

  static ceres::CostFunction* Create(const Rigid3d& bi_from_bj, const Matrix6d& sqrt_information) {
    return new ceres::AutoDiffCostFunction<RelativePoseError, 6, 7, 7>(
        new RelativePoseError(bi_from_bj, sqrt_information));
  }

  PoseBlock measured;
  Matrix6d sqrt_information;
};

/// Square-root information S (upper triangular, S^T S = covariance^-1) of a 6x6 covariance. Throws
/// std::invalid_argument if the covariance is not symmetric positive definite.
Matrix6d SqrtInformation(const Matrix6d& covariance);

}  // namespace lhmap
