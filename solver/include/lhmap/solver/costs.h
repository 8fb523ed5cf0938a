// Every Ceres residual of lhmap's refinement and edge alignment in one place (docs/solver.md):
// small functors in the style of Ceres' examples (a measurement, a templated operator(), a static
// Create(), the maths in a comment), and their reduced forms, one cost function of 7 residuals
// for all points of a solve. Pose blocks are the 7-double blocks of pose_manifold.h. The SLAM
// back-end's factor, RelocalizationError, sits with its API in relocalization_factor.h.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/solver/pose_manifold.h"

namespace lhmap {

// ---------------------------------------------------------------------------------------------
// Per-residual functors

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

/// A map point's distance (pixels) to the nearest image edge at the pose, from a bicubic
/// interpolation of the distance field, divided by sigma_px:   r = D(pi_K(cam_from_map * X)) / s
/// (1 value). Behind the camera the evaluation fails.
struct EdgeDistanceError {
  using Grid = ceres::Grid2D<float, 1>;
  using Interpolator = ceres::BiCubicInterpolator<Grid>;

  EdgeDistanceError(const Interpolator* field, const Eigen::Vector3d& point_in_map,
                    const PinholeCamera& camera, double sigma_px)
      : field(field),
        point_in_map(point_in_map),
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
    const T u = T(fx) * p[0] / p[2] + T(cx);
    const T v = T(fy) * p[1] / p[2] + T(cy);
    T d;
    field->Evaluate(v, u, &d);
    residual[0] = d * T(inv_sigma);
    return true;
  }

  static ceres::CostFunction* Create(const Interpolator* field, const Eigen::Vector3d& point_in_map,
                                     const PinholeCamera& camera, double sigma_px);

  const Interpolator* field;  // not owned
  Eigen::Vector3d point_in_map;
  double fx, fy, cx, cy, inv_sigma;
};

// ---------------------------------------------------------------------------------------------
// Reduced forms
//
// All reprojection residuals of a refinement in one Ceres cost function of 7 residuals: the
// square-root form of their normal equations (docs/solver.md, "Why a reduced residual").
//
// For point i with whitened residual r_i (ReprojectionError), s_i = |r_i|^2, weight w_i and robust
// loss rho, the robust residual is rt_i = sqrt(w_i rho(s_i) / s_i) r_i (so 1/2 |rt_i|^2 is the
// per-point cost Ceres computes with ScaledLoss(rho, w_i)) with tangent Jacobian J_i. With
// H = sum J_i^T J_i = R^T R and b = sum J_i^T rt_i this block returns
//
//   e = [ R^-T b (6 values) ;  sqrt(sum |rt_i|^2 - |R^-T b|^2) ]      Jacobian [R ; 0]
//
// which has exactly the same cost, gradient (J^T rt) and Gauss-Newton matrix (J^T J) as the 2N
// residuals rt_i, so Levenberg-Marquardt takes the same steps and ceres::Covariance gives the same
// covariance, at a fraction of Ceres' per-row cost (refine_residuals_benchmark measures it). Cost
// and gradient also equal those of per-point ReprojectionError blocks with ScaledLoss(rho, w_i);
// their Gauss-Newton matrix differs only by Ceres' robust corrector. Residual-only evaluations
// return [0 ; sqrt(sum |rt_i|^2)]. Points behind the camera fail the evaluation, as
// ReprojectionError does.

/// For a residual r with s = |r|^2, weight w and robust loss values rho = (rho(s), rho'(s),
/// rho''(s)): g and dg/ds of the robust residual rt = g(s) r, g = sqrt(w rho(s) / s).
void RobustResidualScale(double s, double w, const double rho[3], double* g, double* dg_ds);

/// The reduced residual e (7 values) from H = sum J_i^T J_i, b = sum J_i^T rt_i and cost2 =
/// sum |rt_i|^2 (tangent Jacobians J_i of the robust residuals rt_i), and, unless `jacobian` is
/// null, its 7x7 row-major Jacobian with respect to the pose block (shared by the costs of this
/// form: ReprojectionNormalCost, EdgeNormalCost).
void WriteReducedResidual(const Matrix6d& h, const Vector6d& b, double cost2,
                          const double* pose_block, double* residuals, double* jacobian);

class ReprojectionNormalCost final : public ceres::SizedCostFunction<7, 7> {
 public:
  /// Throws std::invalid_argument unless there are as many targets and weights as points.
  ReprojectionNormalCost(const PinholeCamera& camera, double sigma_px,
                         std::vector<Eigen::Vector3d> points_in_map,
                         std::vector<Eigen::Vector2d> targets_px, std::vector<double> weights);

  /// `loss` (null: plain least squares) is not owned and may be swapped between solves; it must
  /// not change otherwise (an evaluation at the pose of the one before it reuses its loss values).
  void set_loss(const ceres::LossFunction* loss);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// The points are evaluated in groups of this many, in structure-of-arrays form (the last group
  /// is filled with copies of the last point at weight 0), so that the compiler can vectorize the
  /// projection and the normal equations (docs/solver.md, "Speed of the refinement").
  static constexpr int kLanes = 4;

 private:
  PinholeCamera camera_;
  double inv_sigma_;
  size_t num_points_;
  uint64_t id_;  // keys the per-thread cache of the last evaluation's values; new with each loss
  // Per point, padded to a multiple of kLanes: the map point, the whitened target and the weight.
  std::vector<double> x_, y_, z_, target_u_, target_v_, weights_;
  const ceres::LossFunction* loss_ = nullptr;
};

/// All EdgeDistanceError residuals of an alignment, each under `loss`, in one cost function of 7
/// residuals: the reduced form above (same cost, gradient and
/// Gauss-Newton matrix, at a fraction of Ceres' per-block cost).
class EdgeNormalCost final : public ceres::SizedCostFunction<7, 7> {
 public:
  /// `field` and `loss` (null: plain least squares) are not owned.
  EdgeNormalCost(const EdgeDistanceError::Interpolator* field, const PinholeCamera& camera,
                 double sigma_px, std::vector<Eigen::Vector3d> points_in_map,
                 const ceres::LossFunction* loss);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  const EdgeDistanceError::Interpolator* field_;
  PinholeCamera camera_;
  double inv_sigma_;
  std::vector<Eigen::Vector3d> points_;
  const ceres::LossFunction* loss_;
};

}  // namespace lhmap
