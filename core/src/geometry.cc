#include "lhmap/core/geometry.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace lhmap {
namespace {

Eigen::Matrix3d ProjectToRotation(const Eigen::Matrix3d& m) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  if (r.determinant() < 0.0) {
    Eigen::Matrix3d u = svd.matrixU();
    u.col(2) *= -1.0;
    r = u * svd.matrixV().transpose();
  }
  return r;
}

}  // namespace

Rigid3d Rigid3d::FromMatrix3x4(const Matrix3x4d& matrix) {
  const Eigen::Quaterniond q(ProjectToRotation(matrix.leftCols<3>()));
  return Rigid3d(q, matrix.col(3));
}

Rigid3d Rigid3d::FromMatrix4x4(const Eigen::Matrix4d& matrix) {
  return FromMatrix3x4(matrix.topRows<3>());
}

Rigid3d Rigid3d::FromEulerXYZ(const Eigen::Vector3d& euler_xyz_rad,
                              const Eigen::Vector3d& translation) {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(euler_xyz_rad.z(), Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(euler_xyz_rad.y(), Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(euler_xyz_rad.x(), Eigen::Vector3d::UnitX());
  return Rigid3d(q, translation);
}

Matrix3x4d Rigid3d::ToMatrix3x4() const {
  Matrix3x4d m;
  m.leftCols<3>() = rotation.toRotationMatrix();
  m.col(3) = translation;
  return m;
}

Eigen::Matrix4d Rigid3d::ToMatrix4x4() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topRows<3>() = ToMatrix3x4();
  return m;
}

Eigen::Vector3d Rigid3d::EulerXYZ() const {
  // R = Rz * Ry * Rx, so R(2,0) = -sin(ry), R(2,1) = cos(ry) sin(rx), R(1,0) = sin(rz) cos(ry).
  const Eigen::Matrix3d r = rotation.toRotationMatrix();
  const double ry = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  double rx, rz;
  if (std::abs(r(2, 0)) < 1.0 - 1e-12) {
    rx = std::atan2(r(2, 1), r(2, 2));
    rz = std::atan2(r(1, 0), r(0, 0));
  } else {  // Gimbal lock: only rx - rz (or rx + rz) is defined; put it all in rx.
    rz = 0.0;
    rx = std::atan2(-r(1, 2), r(1, 1));
  }
  return {rx, ry, rz};
}

Rigid3d Rigid3d::Inverse() const {
  const Eigen::Quaterniond inv = rotation.conjugate();
  return Rigid3d(inv, -(inv * translation));
}

Rigid3d Rigid3d::operator*(const Rigid3d& other) const {
  return Rigid3d(rotation * other.rotation, rotation * other.translation + translation);
}

Rigid3d Interpolate(const Rigid3d& a, const Rigid3d& b, double alpha) {
  return Rigid3d(a.rotation.slerp(alpha, b.rotation),
                 (1.0 - alpha) * a.translation + alpha * b.translation);
}

double RotationAngle(const Rigid3d& a, const Rigid3d& b) {
  return a.rotation.angularDistance(b.rotation);
}

double TranslationDistance(const Rigid3d& a, const Rigid3d& b) {
  return (a.translation - b.translation).norm();
}

PoseError ComputePoseError(const Rigid3d& est_cam_from_map, const Rigid3d& gt_cam_from_map) {
  const Rigid3d err = est_cam_from_map * gt_cam_from_map.Inverse();
  PoseError e;
  e.translation_m = err.translation.norm();
  e.rotation_deg = QuaternionToRotationVector(err.rotation).norm() * 180.0 / M_PI;
  return e;
}

Eigen::Vector3d QuaternionToRotationVector(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() *= -1.0;  // Shortest rotation: angle in [0, pi].
  const double sin_half = q.vec().norm();
  if (sin_half < 1e-12) return 2.0 * q.vec();
  const double angle = 2.0 * std::atan2(sin_half, q.w());
  return q.vec() * (angle / sin_half);
}

Eigen::Quaterniond RotationVectorToQuaternion(const Eigen::Vector3d& rotation_vector) {
  const double angle = rotation_vector.norm();
  if (angle < 1e-12) {
    return Eigen::Quaterniond(1.0, 0.5 * rotation_vector.x(), 0.5 * rotation_vector.y(),
                              0.5 * rotation_vector.z())
        .normalized();
  }
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation_vector / angle));
}

bool IsFinite(const Rigid3d& transform) {
  return transform.rotation.coeffs().allFinite() && transform.translation.allFinite();
}

}  // namespace lhmap
