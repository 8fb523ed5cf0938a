#include "lhmap/solver/reprojection_normal_cost.h"

#include <Eigen/Eigenvalues>
#include <cmath>

#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/residuals.h"

namespace lhmap {

void RobustResidualScale(double s, double w, const double rho[3], double* g, double* dg_ds) {
  if (s > 1e-16) {
    *g = std::sqrt(w * rho[0] / s);
    *dg_ds = *g > 0.0 ? w * (rho[1] * s - rho[0]) / (2.0 * *g * s * s) : 0.0;
  } else {  // rho(s) = s + O(s^2) for Ceres' losses
    *g = std::sqrt(w * rho[1]);
    *dg_ds = 0.0;
  }
}

void WriteReducedResidual(const Matrix6d& h, const Vector6d& b, double cost2,
                          const double* pose_block, double* residuals, double* jacobian) {
  Eigen::Map<Eigen::Matrix<double, 7, 1>> e(residuals);
  if (jacobian == nullptr) {
    e.setZero();
    e[6] = std::sqrt(cost2);
    return;
  }
  // H = V D V^T = R^T R with R = D^1/2 V^T (also for a rank-deficient H), and R^T y = b.
  Eigen::SelfAdjointEigenSolver<Matrix6d> eig(h);
  const Vector6d d = eig.eigenvalues().cwiseMax(0.0);
  const Matrix6d& vecs = eig.eigenvectors();
  const double tiny = 1e-12 * std::max(1.0, d.maxCoeff());
  Matrix6d r_factor;
  Vector6d y;
  const Vector6d vt_b = vecs.transpose() * b;
  for (int k = 0; k < 6; ++k) {
    const double sqrt_d = std::sqrt(d[k]);
    r_factor.row(k) = sqrt_d * vecs.col(k).transpose();
    y[k] = d[k] > tiny ? vt_b[k] / sqrt_d : 0.0;
  }
  e.head<6>() = y;
  e[6] = std::sqrt(std::max(0.0, cost2 - y.squaredNorm()));
  // Ceres multiplies the ambient Jacobian by the manifold's PlusJacobian P (7x6); returning
  // [R; 0] * M with M = MinusJacobian (6x7, M * P = I) hands it exactly [R; 0].
  static const PoseManifold manifold;
  Eigen::Matrix<double, 6, 7, Eigen::RowMajor> minus_jacobian;
  manifold.MinusJacobian(pose_block, minus_jacobian.data());
  Eigen::Map<Eigen::Matrix<double, 7, 7, Eigen::RowMajor>> jac(jacobian);
  jac.topRows<6>() = r_factor * minus_jacobian;
  jac.row(6).setZero();
}

ReprojectionNormalCost::ReprojectionNormalCost(const PinholeCamera& camera, double sigma_px,
                                               std::vector<Eigen::Vector3d> points_in_map,
                                               std::vector<Eigen::Vector2d> targets_px,
                                               std::vector<double> weights)
    : camera_(camera),
      inv_sigma_(1.0 / sigma_px),
      points_(std::move(points_in_map)),
      targets_(std::move(targets_px)),
      weights_(std::move(weights)) {}

bool ReprojectionNormalCost::Evaluate(double const* const* parameters, double* residuals,
                                      double** jacobians) const {
  const Rigid3d cam_from_map = FromPoseBlock(parameters[0]);
  const Eigen::Matrix3d rotation = cam_from_map.rotation.toRotationMatrix();
  const Eigen::Vector3d& translation = cam_from_map.translation;
  const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  const double fx = camera_.fx * inv_sigma_, fy = camera_.fy * inv_sigma_;
  Matrix6d h = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double cost2 = 0.0;  // sum |rt_i|^2
  for (size_t i = 0; i < points_.size(); ++i) {
    const Eigen::Vector3d p = rotation * points_[i] + translation;
    if (p.z() < kMinPointDepthM) return false;
    const double inv_z = 1.0 / p.z();
    const Eigen::Vector2d r(
        (camera_.fx * p.x() * inv_z + camera_.cx - targets_[i].x()) * inv_sigma_,
        (camera_.fy * p.y() * inv_z + camera_.cy - targets_[i].y()) * inv_sigma_);
    const double s = r.squaredNorm();
    double rho[3] = {s, 1.0, 0.0};
    if (loss_ != nullptr) loss_->Evaluate(s, rho);
    const double w = weights_[i];
    cost2 += w * rho[0];
    if (!want_jacobian) continue;
    // rt = g(s) r with g = sqrt(w rho(s) / s); d rt = (g I + 2 g'(s) r r^T) d r.
    double g, dg_ds;
    RobustResidualScale(s, w, rho, &g, &dg_ds);
    // d r / d delta for Plus(x, delta) = [Exp(dtheta) | dt] x, where dp = -[p]x dtheta + dt.
    const double a = fx * inv_z, c = fy * inv_z;
    const double u = p.x() * inv_z, v = p.y() * inv_z;
    Eigen::Matrix<double, 2, 6> dr;
    dr << -fx * u * v, fx * (1.0 + u * u), -fx * v, a, 0.0, -a * u,  //
        -fy * (1.0 + v * v), fy * u * v, fy * u, 0.0, c, -c * v;
    const Eigen::Matrix2d correction =
        g * Eigen::Matrix2d::Identity() + 2.0 * dg_ds * r * r.transpose();
    const Eigen::Matrix<double, 2, 6> jt = correction * dr;
    h.noalias() += jt.transpose() * jt;
    b.noalias() += jt.transpose() * (g * r);
  }
  WriteReducedResidual(h, b, cost2, parameters[0], residuals,
                       want_jacobian ? jacobians[0] : nullptr);
  return true;
}

}  // namespace lhmap
