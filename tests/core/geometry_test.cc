#include "lhmap/core/geometry.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kTol = 1e-9;
constexpr int kTrials = 200;

void ExpectNear(const Rigid3d& a, const Rigid3d& b, double tol) {
  EXPECT_LT(RotationAngle(a, b), tol);
  EXPECT_LT(TranslationDistance(a, b), tol);
}

TEST(Rigid3d, InverseAndCompositionIdentities) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d a = test::RandomRigid(rng), b = test::RandomRigid(rng),
                  c = test::RandomRigid(rng);
    ExpectNear(a * a.Inverse(), Rigid3d(), kTol);
    ExpectNear(a.Inverse() * a, Rigid3d(), kTol);
    ExpectNear((a * b) * c, a * (b * c), kTol);
    ExpectNear((a * b).Inverse(), b.Inverse() * a.Inverse(), kTol);
    const Eigen::Vector3d p = Eigen::Vector3d::Random() * 5.0;
    EXPECT_LT(((a * b) * p - a * (b * p)).norm(), kTol);
    EXPECT_LT((a.Inverse() * (a * p) - p).norm(), kTol);
  }
}

TEST(Rigid3d, MatrixRoundTrips) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d a = test::RandomRigid(rng);
    ExpectNear(Rigid3d::FromMatrix3x4(a.ToMatrix3x4()), a, kTol);
    ExpectNear(Rigid3d::FromMatrix4x4(a.ToMatrix4x4()), a, kTol);
    const Eigen::Vector3d p = Eigen::Vector3d::Random();
    const Eigen::Vector4d ph(p.x(), p.y(), p.z(), 1.0);
    EXPECT_LT(((a.ToMatrix4x4() * ph).head<3>() - a * p).norm(), kTol);
    EXPECT_LT((a.Inverse().ToMatrix4x4() - a.ToMatrix4x4().inverse()).norm(), kTol);
  }
}

TEST(Rigid3d, FromMatrixProjectsNearlyOrthonormalRotations) {
  // KITTI's poses are orthonormal to ~1e-6 only.
  Matrix3x4d m = Matrix3x4d::Zero();
  m.leftCols<3>() = Eigen::Matrix3d::Identity() * (1.0 + 1e-6);
  m(0, 1) = 2e-6;
  const Rigid3d r = Rigid3d::FromMatrix3x4(m);
  EXPECT_NEAR(r.rotation.norm(), 1.0, 1e-12);
  EXPECT_LT(r.rotation.angularDistance(Eigen::Quaterniond::Identity()), 1e-5);
}

TEST(Rigid3d, EulerXYZRoundTripAndOrder) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.4, 1.4);
  for (int i = 0; i < kTrials; ++i) {
    const Eigen::Vector3d e(u(rng), u(rng), u(rng));
    const Rigid3d r = Rigid3d::FromEulerXYZ(e, Eigen::Vector3d::Zero());
    EXPECT_LT((r.EulerXYZ() - e).norm(), 1e-9);
  }
  // Order: about x first, then y, then z (fixed axes): R = Rz * Ry * Rx.
  const Rigid3d rx = Rigid3d::FromEulerXYZ({0.3, 0, 0}, Eigen::Vector3d::Zero());
  const Rigid3d ry = Rigid3d::FromEulerXYZ({0, 0.2, 0}, Eigen::Vector3d::Zero());
  const Rigid3d rz = Rigid3d::FromEulerXYZ({0, 0, 0.1}, Eigen::Vector3d::Zero());
  ExpectNear(Rigid3d::FromEulerXYZ({0.3, 0.2, 0.1}, Eigen::Vector3d::Zero()), rz * ry * rx, kTol);
}

TEST(Rigid3d, InterpolateEndpointsAndMidpoint) {
  std::mt19937_64 rng(4);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d a = test::RandomRigid(rng), b = test::RandomRigid(rng);
    ExpectNear(Interpolate(a, b, 0.0), a, kTol);
    ExpectNear(Interpolate(a, b, 1.0), b, kTol);
    const Rigid3d mid = Interpolate(a, b, 0.5);
    EXPECT_NEAR(RotationAngle(a, mid), 0.5 * RotationAngle(a, b), 1e-9);
    EXPECT_NEAR(RotationAngle(mid, b), 0.5 * RotationAngle(a, b), 1e-9);
    EXPECT_LT((mid.translation - 0.5 * (a.translation + b.translation)).norm(), kTol);
  }
}

TEST(Rigid3d, AngleAndDistanceOfKnownTransforms) {
  const Rigid3d a;
  const Rigid3d b(Eigen::Quaterniond(Eigen::AngleAxisd(0.25, Eigen::Vector3d::UnitY())),
                  Eigen::Vector3d(3.0, 4.0, 0.0));
  EXPECT_NEAR(RotationAngle(a, b), 0.25, kTol);
  EXPECT_NEAR(TranslationDistance(a, b), 5.0, kTol);
  EXPECT_NEAR(RotationAngle(b, a), 0.25, kTol);
}

TEST(PoseError, IsTheAppliedPerturbation) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d gt = test::RandomRigid(rng, 100.0);
    const Rigid3d delta(Eigen::Quaterniond(Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX())),
                        Eigen::Vector3d(1.0, 2.0, 2.0));
    const PoseError e = ComputePoseError(delta * gt, gt);
    EXPECT_NEAR(e.translation_m, 3.0, 1e-9);
    EXPECT_NEAR(e.rotation_deg, 0.1 * 180.0 / M_PI, 1e-9);
  }
}

TEST(RotationVector, RoundTripIncludingSmallAndLargeAngles) {
  std::mt19937_64 rng(6);
  std::normal_distribution<double> n(0.0, 1.0);
  for (double angle : {0.0, 1e-10, 1e-4, 0.5, 3.0, M_PI - 1e-6}) {
    Eigen::Vector3d axis(n(rng), n(rng), n(rng));
    axis.normalize();
    const Eigen::Vector3d v = axis * angle;
    EXPECT_LT((QuaternionToRotationVector(RotationVectorToQuaternion(v)) - v).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace lhmap
