// Rigid transforms named after what they map (docs/conventions.md): `cam_from_map * p_map` is the
// point in camera coordinates.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lhmap {

using Matrix3x4d = Eigen::Matrix<double, 3, 4>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// A rigid transform: a unit quaternion (Eigen storage order x, y, z, w) and a translation in
/// metres. `b_from_a * p_a = rotation * p_a + translation`.
struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& rotation, const Eigen::Vector3d& translation)
      : rotation(rotation.normalized()), translation(translation) {}

  /// From the top 3x4 of a homogeneous matrix [R | t]. R is projected onto SO(3) (KITTI's poses are
  /// only orthonormal to ~1e-6).
  static Rigid3d FromMatrix3x4(const Matrix3x4d& matrix);
  static Rigid3d FromMatrix4x4(const Eigen::Matrix4d& matrix);
  /// R = Rz(rz) * Ry(ry) * Rx(rx): rotate about x first, then y, then z, all about fixed axes
  /// (Blender/mathutils 'XYZ', what CMRNet's perturbation uses). Angles in radians.
  static Rigid3d FromEulerXYZ(const Eigen::Vector3d& euler_xyz_rad,
                              const Eigen::Vector3d& translation);

  Matrix3x4d ToMatrix3x4() const;
  Eigen::Matrix4d ToMatrix4x4() const;
  /// Inverse of FromEulerXYZ: (rx, ry, rz) in radians with ry in [-pi/2, pi/2].
  Eigen::Vector3d EulerXYZ() const;

  Rigid3d Inverse() const;
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const {
    return rotation * point + translation;
  }
  /// Composition: (c_from_b * b_from_a) = c_from_a.
  Rigid3d operator*(const Rigid3d& other) const;
};

/// Interpolates between two transforms: slerp on the rotation, linear on the translation.
/// `alpha = 0` gives `a`, `alpha = 1` gives `b`.
Rigid3d Interpolate(const Rigid3d& a, const Rigid3d& b, double alpha);

/// Angle in radians of the rotation that takes `a`'s rotation to `b`'s, in [0, pi].
double RotationAngle(const Rigid3d& a, const Rigid3d& b);
/// Euclidean distance between the two translations in metres.
double TranslationDistance(const Rigid3d& a, const Rigid3d& b);

/// The evaluation error of an estimate (docs/conventions.md): est_cam_from_map *
/// gt_cam_from_map^-1.
struct PoseError {
  double translation_m = 0.0;
  double rotation_deg = 0.0;
};
PoseError ComputePoseError(const Rigid3d& est_cam_from_map, const Rigid3d& gt_cam_from_map);

/// Rotation vector (axis * angle, radians) of a unit quaternion, angle in [0, pi].
Eigen::Vector3d QuaternionToRotationVector(const Eigen::Quaterniond& q);
Eigen::Quaterniond RotationVectorToQuaternion(const Eigen::Vector3d& rotation_vector);

bool IsFinite(const Rigid3d& transform);

}  // namespace lhmap
