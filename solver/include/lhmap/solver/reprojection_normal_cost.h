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
#pragma once

#include <ceres/ceres.h>

#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"

namespace lhmap {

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
  /// `loss` (null: plain least squares) is not owned and may be swapped between solves.
  ReprojectionNormalCost(const PinholeCamera& camera, double sigma_px,
                         std::vector<Eigen::Vector3d> points_in_map,
                         std::vector<Eigen::Vector2d> targets_px, std::vector<double> weights);

  void set_loss(const ceres::LossFunction* loss) { loss_ = loss; }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

 private:
  PinholeCamera camera_;
  double inv_sigma_;
  std::vector<Eigen::Vector3d> points_;
  std::vector<Eigen::Vector2d> targets_;
  std::vector<double> weights_;
  const ceres::LossFunction* loss_ = nullptr;
};

}  // namespace lhmap
