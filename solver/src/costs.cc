#include "lhmap/solver/costs.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <cmath>
#include <stdexcept>

namespace lhmap {

Matrix6d SqrtInformation(const Matrix6d& covariance) {
  if (!covariance.allFinite() || !covariance.isApprox(covariance.transpose(), 1e-9)) {
    throw std::invalid_argument("covariance must be finite and symmetric");
  }
  const Matrix6d information = covariance.inverse();
  Eigen::LLT<Matrix6d> llt(information);
  if (llt.info() != Eigen::Success || !information.allFinite()) {
    throw std::invalid_argument("covariance must be positive definite");
  }
  // information = L L^T, so S = L^T gives S^T S = information.
  return llt.matrixL().transpose();
}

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

ceres::CostFunction* EdgeDistanceError::Create(const Interpolator* field,
                                               const Eigen::Vector3d& point_in_map,
                                               const PinholeCamera& camera, double sigma_px) {
  return new ceres::AutoDiffCostFunction<EdgeDistanceError, 1, 7>(
      new EdgeDistanceError(field, point_in_map, camera, sigma_px));
}

EdgeNormalCost::EdgeNormalCost(const EdgeDistanceError::Interpolator* field,
                               const PinholeCamera& camera, double sigma_px,
                               std::vector<Eigen::Vector3d> points_in_map,
                               const ceres::LossFunction* loss)
    : field_(field),
      camera_(camera),
      inv_sigma_(1.0 / sigma_px),
      points_(std::move(points_in_map)),
      loss_(loss) {}

bool EdgeNormalCost::Evaluate(double const* const* parameters, double* residuals,
                              double** jacobians) const {
  const Rigid3d cam_from_map = FromPoseBlock(parameters[0]);
  const Eigen::Matrix3d rotation = cam_from_map.rotation.toRotationMatrix();
  const Eigen::Vector3d& translation = cam_from_map.translation;
  const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;
  Matrix6d h = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  double cost2 = 0.0;
  for (const Eigen::Vector3d& x : points_) {
    const Eigen::Vector3d p = rotation * x + translation;
    if (p.z() < kMinPointDepthM) return false;
    const double inv_z = 1.0 / p.z();
    const double un = p.x() * inv_z, vn = p.y() * inv_z;
    double d, dd_dv, dd_du;
    field_->Evaluate(camera_.fy * vn + camera_.cy, camera_.fx * un + camera_.cx, &d, &dd_dv,
                     &dd_du);
    const double r = d * inv_sigma_;
    const double s = r * r;
    double rho[3] = {s, 1.0, 0.0};
    if (loss_ != nullptr) loss_->Evaluate(s, rho);
    cost2 += rho[0];
    if (!want_jacobian) continue;
    double g, dg_ds;
    RobustResidualScale(s, 1.0, rho, &g, &dg_ds);
    // d(u, v) / d delta for Plus(x, delta) = [Exp(dtheta) | dt] x (dp = -[p]x dtheta + dt),
    // as in ReprojectionNormalCost; then the chain through the field's gradient.
    const double fx = camera_.fx, fy = camera_.fy, a = fx * inv_z, c = fy * inv_z;
    Eigen::Matrix<double, 2, 6> duv;
    duv << -fx * un * vn, fx * (1.0 + un * un), -fx * vn, a, 0.0, -a * un,  //
        -fy * (1.0 + vn * vn), fy * un * vn, fy * un, 0.0, c, -c * vn;
    const Eigen::Matrix<double, 1, 6> dr = inv_sigma_ * (dd_du * duv.row(0) + dd_dv * duv.row(1));
    const Eigen::Matrix<double, 1, 6> jt = (g + 2.0 * dg_ds * s) * dr;
    h.noalias() += jt.transpose() * jt;
    b.noalias() += jt.transpose() * (g * r);
  }
  WriteReducedResidual(h, b, cost2, parameters[0], residuals,
                       want_jacobian ? jacobians[0] : nullptr);
  return true;
}

}  // namespace lhmap
