// The pose parameter block and its tangent convention (docs/solver.md, "Tangent convention").
//
// A pose block is 7 doubles [qx, qy, qz, qw, tx, ty, tz]: Eigen's quaternion storage order, then
// the translation, of a transform b_from_a. Its tangent vector delta = [dtheta (rad, 3), dt (m, 3)]
// is a small rigid motion applied on the left, in frame b:
//
//   Plus(x, delta)  = [Exp(dtheta) | dt] * x  = ( Exp(dtheta) * q_x ,  Exp(dtheta) * t_x + dt )
//   Minus(y, x)     = ( Log(R_e) , t_e )   of the increment  e = y * x^-1
//
// For cam_from_map this is a rotation about the camera centre plus a shift in camera coordinates,
// and Minus(estimate, truth) is exactly the evaluation error of docs/conventions.md
// (est_cam_from_map * gt_cam_from_map^-1). Covariances and the relocalization factor use this
// convention.
#pragma once

#include <ceres/autodiff_manifold.h>
#include <ceres/rotation.h>

#include <array>

#include "lhmap/core/geometry.h"

namespace lhmap {

using PoseBlock = std::array<double, 7>;

inline PoseBlock ToPoseBlock(const Rigid3d& b_from_a) {
  const Eigen::Quaterniond& q = b_from_a.rotation;
  const Eigen::Vector3d& t = b_from_a.translation;
  return {q.x(), q.y(), q.z(), q.w(), t.x(), t.y(), t.z()};
}

inline Rigid3d FromPoseBlock(const double* block) {
  return Rigid3d(Eigen::Quaterniond(block[3], block[0], block[1], block[2]),
                 Eigen::Vector3d(block[4], block[5], block[6]));
}

namespace pose_math {

/// out = q_a * q_b, quaternions in (x, y, z, w) order.
template <typename T>
void QuaternionProductXyzw(const T* a, const T* b, T* out) {
  out[3] = a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2];
  out[0] = a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1];
  out[1] = a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0];
  out[2] = a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3];
}

/// Rotation vector (full angle) of a unit quaternion in (x, y, z, w) order.
template <typename T>
void QuaternionLog(const T* q_xyzw, T* rotation_vector) {
  const T q_wxyz[4] = {q_xyzw[3], q_xyzw[0], q_xyzw[1], q_xyzw[2]};
  ceres::QuaternionToAngleAxis(q_wxyz, rotation_vector);
}

/// Unit quaternion (x, y, z, w) of a rotation vector.
template <typename T>
void QuaternionExp(const T* rotation_vector, T* q_xyzw) {
  T q_wxyz[4];
  ceres::AngleAxisToQuaternion(rotation_vector, q_wxyz);
  q_xyzw[0] = q_wxyz[1];
  q_xyzw[1] = q_wxyz[2];
  q_xyzw[2] = q_wxyz[3];
  q_xyzw[3] = q_wxyz[0];
}

/// p_b = b_from_a * p_a for a pose block.
template <typename T, typename P>
void TransformPoint(const T* b_from_a, const P* p_a, T* p_b) {
  const T q_wxyz[4] = {b_from_a[3], b_from_a[0], b_from_a[1], b_from_a[2]};
  const T p[3] = {T(p_a[0]), T(p_a[1]), T(p_a[2])};
  ceres::UnitQuaternionRotatePoint(q_wxyz, p, p_b);
  for (int i = 0; i < 3; ++i) p_b[i] += b_from_a[4 + i];
}

/// Minus(y, x) of the header comment, 6 values.
template <typename T, typename U>
void PoseMinus(const T* y, const U* x, T* y_minus_x) {
  // e = y * x^-1 = ( q_y q_x^-1 , t_y - R_e t_x ).
  T e[7];
  e[0] = T(-x[0]);
  e[1] = T(-x[1]);
  e[2] = T(-x[2]);
  e[3] = T(x[3]);
  T q_e[4];
  QuaternionProductXyzw(y, e, q_e);
  for (int i = 0; i < 4; ++i) e[i] = q_e[i];
  for (int i = 4; i < 7; ++i) e[i] = T(0);
  const T t_x[3] = {T(x[4]), T(x[5]), T(x[6])};
  T rotated[3];
  TransformPoint(e, t_x, rotated);
  QuaternionLog(q_e, y_minus_x);
  for (int i = 0; i < 3; ++i) y_minus_x[3 + i] = y[4 + i] - rotated[i];
}

/// c_from_a = c_from_b * b_from_a for pose blocks.
template <typename T, typename U>
void ComposePoses(const T* c_from_b, const U* b_from_a, T* c_from_a) {
  const T q_ba[4] = {T(b_from_a[0]), T(b_from_a[1]), T(b_from_a[2]), T(b_from_a[3])};
  QuaternionProductXyzw(c_from_b, q_ba, c_from_a);
  const T t_ba[3] = {T(b_from_a[4]), T(b_from_a[5]), T(b_from_a[6])};
  TransformPoint(c_from_b, t_ba, c_from_a + 4);
}

/// a_from_b of a pose block b_from_a.
template <typename T>
void InvertPose(const T* b_from_a, T* a_from_b) {
  a_from_b[0] = -b_from_a[0];
  a_from_b[1] = -b_from_a[1];
  a_from_b[2] = -b_from_a[2];
  a_from_b[3] = b_from_a[3];
  const T zero[7] = {a_from_b[0], a_from_b[1], a_from_b[2], a_from_b[3], T(0), T(0), T(0)};
  T rotated[3];
  TransformPoint(zero, b_from_a + 4, rotated);
  for (int i = 0; i < 3; ++i) a_from_b[4 + i] = -rotated[i];
}

}  // namespace pose_math

/// The Plus and Minus of the header comment, for ceres::AutoDiffManifold.
struct PoseManifoldFunctor {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* x_plus_delta) const {
    T increment[7];
    pose_math::QuaternionExp(delta, increment);
    for (int i = 0; i < 3; ++i) increment[4 + i] = delta[3 + i];
    pose_math::ComposePoses(increment, x, x_plus_delta);
    return true;
  }
  template <typename T>
  bool Minus(const T* y, const T* x, T* y_minus_x) const {
    pose_math::PoseMinus(y, x, y_minus_x);
    return true;
  }
};

using PoseManifold = ceres::AutoDiffManifold<PoseManifoldFunctor, 7, 6>;

/// A new PoseManifold for Problem::SetManifold (the problem takes ownership).
inline ceres::Manifold* NewPoseManifold() { return new PoseManifold(); }

}  // namespace lhmap
