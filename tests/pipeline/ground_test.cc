// The ground step (lhmap/pipeline/ground.h): the road plane fitted below the camera, the snap to
// the rig's height and tilt, the information it adds to a covariance, its crop box and the
// calibration from known poses. Seeded synthetic roads; no network.
#include "lhmap/pipeline/ground.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include "test_util.h"

namespace lhmap::pipeline {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kNoiseM = 0.01;        // the synthetic road's point noise (normal to it)
constexpr double kPlaneAngleDeg = 0.1;  // a fit of ~1000 such points is this near the true normal
constexpr double kPlaneHeightM = 0.005;
constexpr double kExact = 1e-9;

// The rig of these tests: the road's normal 1 deg off the camera's -y, the camera 1.6 m above it.
GroundOptions Rig() {
  GroundOptions o;
  o.enabled = true;
  const Eigen::Vector3d up =
      Eigen::AngleAxisd(1.0 * kDeg, Eigen::Vector3d::UnitZ()) * Eigen::Vector3d(0, -1, 0);
  o.camera_up = {up.x(), up.y(), up.z()};
  o.height_m = 1.6;
  return o;
}

// KITTI's axes: camera z = LiDAR x, camera x = -LiDAR y, camera y = -LiDAR z.
Rigid3d CamFromVelo() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0, -0.08, -0.27));
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::min(1.0, a.normalized().dot(b.normalized()))) / kDeg;
}

// A world whose road is the plane y = 0 of the map frame, upward normal -y (the map frame's y is
// down, as a KITTI map's), a point every 0.1 m with noise, plus a wall and clutter above it.
PointMap RoadWorld(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, kNoiseM);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  PointMap map;
  for (double x = -8.0; x <= 8.0; x += 0.1) {
    for (double z = -8.0; z <= 8.0; z += 0.1) {
      map.points.emplace_back(x, noise(rng), z);
    }
  }
  for (double y = -3.0; y < 0.0; y += 0.1) {  // a wall at x = 2.5
    for (double z = -8.0; z <= 8.0; z += 0.1) map.points.emplace_back(2.5, y, z);
  }
  for (int i = 0; i < 3000; ++i) {  // clutter up to 1 m above the road
    map.points.emplace_back(16.0 * unit(rng) - 8.0, -unit(rng), 16.0 * unit(rng) - 8.0);
  }
  map.intensity.assign(map.points.size(), 0.5f);
  return map;
}

// The rig's pose over the road at (x, z) with heading `yaw_deg`: camera_up along the road's
// normal, the camera height_m above it.
Rigid3d RigPose(const GroundOptions& o, double x, double z, double yaw_deg) {
  // map_from_cam: rotation taking camera_up to the map's up (-y), then the heading about it.
  const Eigen::Quaterniond level =
      Eigen::Quaterniond::FromTwoVectors(o.CameraUp(), Eigen::Vector3d(0, -1, 0));
  const Eigen::Quaterniond heading(Eigen::AngleAxisd(yaw_deg * kDeg, Eigen::Vector3d::UnitY()));
  const Rigid3d map_from_cam(heading * level, Eigen::Vector3d(x, -o.height_m, z));
  return map_from_cam.Inverse();
}

// The map's points in the camera frame at `cam_from_map`.
std::vector<Eigen::Vector3f> InCamera(const PointMap& map, const Rigid3d& cam_from_map) {
  std::vector<Eigen::Vector3f> out;
  for (const Eigen::Vector3f& p : map.points) {
    out.push_back((cam_from_map * p.cast<double>()).cast<float>());
  }
  return out;
}

// The camera's height above the map's road (y = 0) and the angle of its camera_up to the road's
// normal.
double HeightOf(const Rigid3d& cam_from_map) { return -cam_from_map.Inverse().translation.y(); }
double TiltErrorDeg(const GroundOptions& o, const Rigid3d& cam_from_map) {
  return AngleDeg(cam_from_map.Inverse().rotation * o.CameraUp(), Eigen::Vector3d(0, -1, 0));
}

TEST(GroundTest, TheRoadPlaneIsFoundAmongAWallAndClutter) {
  const GroundOptions o = Rig();
  const PointMap world = RoadWorld(1);
  const Rigid3d at = RigPose(o, 0.3, -0.2, 20.0);
  const std::optional<GroundPlane> plane = FitGroundPlane(o, InCamera(world, at));
  ASSERT_TRUE(plane.has_value());
  EXPECT_LT(AngleDeg(plane->normal, o.CameraUp()), kPlaneAngleDeg);
  EXPECT_NEAR(plane->distance_m, o.height_m, kPlaneHeightM);
  EXPECT_GT(plane->inliers, 2000);  // pi 3^2 m^2 at 100 points per m^2, most within 3 sigma
  EXPECT_GT(plane->candidates, plane->inliers);
  // The same points give the same plane (the RANSAC's seed is fixed), in any order.
  std::vector<Eigen::Vector3f> shuffled = InCamera(world, at);
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937(2));
  const std::optional<GroundPlane> again = FitGroundPlane(o, shuffled);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->normal, plane->normal);
  EXPECT_EQ(again->distance_m, plane->distance_m);
  EXPECT_EQ(again->inliers, plane->inliers);
}

TEST(GroundTest, NoPlaneFromTooFewPointsOrFromAWallAlone) {
  GroundOptions o = Rig();
  const PointMap world = RoadWorld(2);
  const std::vector<Eigen::Vector3f> points = InCamera(world, RigPose(o, 0.0, 0.0, 0.0));
  o.min_inliers = 1000000;
  EXPECT_FALSE(FitGroundPlane(o, points).has_value());
  // A wall's points, placed in the window below the camera: tilted 90 deg from camera_up.
  o = Rig();
  std::vector<Eigen::Vector3f> wall;
  for (double y = 1.2; y < 2.0; y += 0.05) {
    for (double z = -2.5; z < 2.5; z += 0.05) wall.emplace_back(0.5f, y, z);
  }
  EXPECT_FALSE(FitGroundPlane(o, wall).has_value());
  EXPECT_FALSE(FitGroundPlane(o, {}).has_value());
}

// An estimate off in height, pitch, roll, heading and position along the road: the snap puts
// height and tilt right and leaves heading and position along the road as they were.
TEST(GroundTest, TheSnapSetsHeightAndTiltAndKeepsHeadingAndPositionAlongTheRoad) {
  const GroundOptions o = Rig();
  const PointMap world = RoadWorld(3);
  const Rigid3d truth = RigPose(o, 0.0, 0.0, 10.0);
  const Rigid3d error(Eigen::Quaterniond(Eigen::AngleAxisd(0.8 * kDeg, Eigen::Vector3d::UnitX()) *
                                         Eigen::AngleAxisd(1.5 * kDeg, Eigen::Vector3d::UnitZ()) *
                                         Eigen::AngleAxisd(2.0 * kDeg, Eigen::Vector3d::UnitY())),
                      Eigen::Vector3d(0.2, 0.15, -0.3));
  const Rigid3d estimate = error * truth;
  ASSERT_GT(TiltErrorDeg(o, estimate), 1.0);
  ASSERT_GT(std::abs(HeightOf(estimate) - o.height_m), 0.1);
  const std::optional<GroundPlane> plane = FitGroundPlane(o, InCamera(world, estimate));
  ASSERT_TRUE(plane.has_value());
  const Rigid3d snapped = SnapToGround(o, *plane, estimate, TiltSource::kSolve);
  EXPECT_LT(TiltErrorDeg(o, snapped), kPlaneAngleDeg);
  EXPECT_NEAR(HeightOf(snapped), o.height_m, kPlaneHeightM);
  // The camera centre moved along the road's normal only, and the optical axis' heading stayed.
  const Eigen::Vector3d moved = snapped.Inverse().translation - estimate.Inverse().translation;
  EXPECT_LT(std::hypot(moved.x(), moved.z()), 0.01 * moved.norm() + 1e-4);
  auto heading_deg = [](const Rigid3d& cam_from_map) {
    const Eigen::Vector3d forward = cam_from_map.Inverse().rotation * Eigen::Vector3d::UnitZ();
    return std::atan2(forward.x(), forward.z()) / kDeg;
  };
  EXPECT_NEAR(heading_deg(snapped), heading_deg(estimate), 0.05);
  // A plane already at the rig's values changes nothing.
  GroundPlane level;
  level.normal = o.CameraUp();
  level.distance_m = o.height_m;
  const Rigid3d same = SnapToGround(o, level, estimate, TiltSource::kSolve);
  EXPECT_LT(TranslationDistance(same, estimate), kExact);
  EXPECT_LT(same.rotation.angularDistance(estimate.rotation), kExact);
}

// With a tilt tolerance the snap of an estimate from a solve turns a plane tilted within it not at
// all and one tilted beyond it onto the tolerance's edge, about the axis across the normal and
// camera_up; an estimate without a solve is turned whole; either way the height ends at the rig's.
// Exact planes, so the checks are exact.
TEST(GroundTest, ATiltWithinTheToleranceIsKeptAndOneBeyondItEndsAtItsEdge) {
  GroundOptions o = Rig();
  o.tilt_tolerance_deg = 0.2;
  const Rigid3d estimate = RigPose(o, 1.0, -2.0, 30.0);
  // The plane as the snapped camera sees it: normal R n, distance d - (R n) . t.
  auto plane_after = [&](const GroundPlane& plane, const Rigid3d& snapped) {
    const Rigid3d delta = snapped * estimate.Inverse();
    GroundPlane out = plane;
    out.normal = delta.rotation * plane.normal;
    out.distance_m = plane.distance_m - out.normal.dot(delta.translation);
    return out;
  };
  const Eigen::Vector3d up = o.CameraUp();
  const Eigen::Vector3d across = up.unitOrthogonal();
  for (const double tilt_deg : {0.1, 0.19, 0.5, 2.0}) {
    GroundPlane plane;
    plane.normal = Eigen::AngleAxisd(tilt_deg * kDeg, across) * up;
    plane.distance_m = o.height_m + 0.07;
    const Rigid3d snapped = SnapToGround(o, plane, estimate, TiltSource::kSolve);
    const GroundPlane after = plane_after(plane, snapped);
    EXPECT_NEAR(after.distance_m, o.height_m, kExact) << tilt_deg;
    const double expected_deg = std::min(tilt_deg, o.tilt_tolerance_deg);
    EXPECT_NEAR(AngleDeg(after.normal, up), expected_deg, 1e-5) << tilt_deg;
    // An estimate without a solve of its own is turned onto camera_up whatever the tolerance.
    const GroundPlane whole =
        plane_after(plane, SnapToGround(o, plane, estimate, TiltSource::kNone));
    EXPECT_NEAR(whole.distance_m, o.height_m, kExact) << tilt_deg;
    EXPECT_LT(AngleDeg(whole.normal, up), 1e-5) << tilt_deg;
    // Turned towards camera_up in the plane of the two (no turn about camera_up itself).
    EXPECT_NEAR(after.normal.dot(up.cross(plane.normal).normalized()), 0.0, kExact) << tilt_deg;
    EXPECT_NEAR(snapped.rotation.angularDistance(estimate.rotation) / kDeg, tilt_deg - expected_deg,
                1e-5)
        << tilt_deg;
  }
  // A tolerance of 0 turns the normal onto camera_up.
  o.tilt_tolerance_deg = 0.0;
  GroundPlane plane;
  plane.normal = Eigen::AngleAxisd(0.1 * kDeg, across) * up;
  plane.distance_m = o.height_m;
  EXPECT_LT(
      AngleDeg(plane_after(plane, SnapToGround(o, plane, estimate, TiltSource::kSolve)).normal, up),
      1e-5);
  o.tilt_tolerance_deg = -0.1;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

// The information form: (cov^-1 + H^T W H)^-1 computed directly agrees with the Woodbury form, the
// constrained directions end near their sigmas, and the others keep their variance.
TEST(GroundTest, TheGroundsInformationTightensTiltAndHeightOnly) {
  const GroundOptions o = Rig();
  Matrix6d cov = Matrix6d::Identity() * 0.04;
  cov(3, 4) = cov(4, 3) = 0.01;  // some correlation
  const Matrix6d out = AddGroundInformation(o, cov);
  // The direct form.
  const Eigen::Vector3d up = o.CameraUp();
  const Eigen::Vector3d a = up.unitOrthogonal();
  const Eigen::Vector3d b = up.cross(a);
  Eigen::Matrix<double, 3, 6> h = Eigen::Matrix<double, 3, 6>::Zero();
  h.block<1, 3>(0, 0) = a.transpose() / (o.sigma_tilt_deg * kDeg);
  h.block<1, 3>(1, 0) = b.transpose() / (o.sigma_tilt_deg * kDeg);
  h.block<1, 3>(2, 3) = up.transpose() / o.sigma_height_m;
  const Matrix6d direct = (cov.inverse() + h.transpose() * h).inverse();
  EXPECT_LT((out - direct).cwiseAbs().maxCoeff(), 1e-12);
  // Height's variance: one measurement of it with sigma_height_m fused with the prior's (v), so
  // v sigma^2 / (v + sigma^2), near sigma^2 as the prior is far wider; the heading's unchanged.
  const Eigen::Matrix<double, 6, 1> height_dir =
      (Eigen::Matrix<double, 6, 1>() << 0, 0, 0, up).finished();
  const double v = height_dir.dot(cov * height_dir), s2 = o.sigma_height_m * o.sigma_height_m;
  EXPECT_NEAR(height_dir.dot(out * height_dir), v * s2 / (v + s2), 1e-12);
  const Eigen::Matrix<double, 6, 1> heading_dir =
      (Eigen::Matrix<double, 6, 1>() << up, 0, 0, 0).finished();
  EXPECT_NEAR(heading_dir.dot(out * heading_dir), 0.04, 1e-9);
  EXPECT_TRUE(out.isApprox(out.transpose()));
}

// Every point the fit could use at an estimate lies inside the crop box in the LiDAR frame.
TEST(GroundTest, TheCropBoxHoldsEveryCandidate) {
  const GroundOptions o = Rig();
  const CropOptions crop = GroundCrop(o, CamFromVelo());
  const Eigen::Vector3d up = o.CameraUp();
  const Eigen::Vector3d a = up.unitOrthogonal(), b = up.cross(a);
  const Rigid3d velo_from_cam = CamFromVelo().Inverse();
  for (double r : {0.0, o.radius_m}) {
    for (double angle = 0.0; angle < 360.0; angle += 15.0) {
      for (double h : {o.height_m - o.window_m, o.height_m + o.window_m}) {
        const Eigen::Vector3d p_cam =
            r * (std::cos(angle * kDeg) * a + std::sin(angle * kDeg) * b) - h * up;
        const Eigen::Vector3d v = velo_from_cam * p_cam;
        EXPECT_GE(v.x(), crop.x_min_m);
        EXPECT_LE(v.x(), crop.x_max_m);
        EXPECT_GE(v.y(), crop.y_min_m);
        EXPECT_LE(v.y(), crop.y_max_m);
        EXPECT_GE(v.z(), crop.z_min_m);
        EXPECT_LE(v.z(), crop.z_max_m);
      }
    }
  }
  EXPECT_NO_THROW(crop.Check());
}

// Known poses over the road give the rig's normal and height back; a map without a road throws.
TEST(GroundTest, CalibrationRecoversTheRigFromKnownPoses) {
  const GroundOptions rig = Rig();
  const PointMap world = RoadWorld(4);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 6; ++i) poses.push_back(RigPose(rig, -2.0 + 0.8 * i, 1.0 - 0.3 * i, 15 * i));
  GroundOptions guess;  // the defaults: straight down, 1.65 m
  const GroundCalibration c = CalibrateGround(guess, world, poses, CamFromVelo());
  EXPECT_EQ(c.frames, 6);
  EXPECT_EQ(c.frames_without, 0);
  EXPECT_LT(AngleDeg(c.camera_up, rig.CameraUp()), kPlaneAngleDeg);
  EXPECT_NEAR(c.height_m, rig.height_m, kPlaneHeightM);
  EXPECT_LT(c.sd_height_m, kPlaneHeightM);
  EXPECT_LT(c.sd_tilt_deg, kPlaneAngleDeg);
  PointMap sky;
  sky.points.emplace_back(0.0f, -20.0f, 0.0f);
  EXPECT_THROW(CalibrateGround(guess, sky, poses, CamFromVelo()), std::invalid_argument);
}

TEST(GroundTest, BadOptionsNameTheirKey) {
  GroundOptions o;
  o.camera_up = {0.0, 0.0};
  EXPECT_NE(test::CheckError(o).find("ground.camera_up"), std::string::npos);
  o.camera_up = {0.0, 0.0, 0.0};
  EXPECT_NE(test::CheckError(o).find("ground.camera_up"), std::string::npos);
  o = GroundOptions();
  o.radius_m = 0.0;
  EXPECT_NE(test::CheckError(o).find("ground.radius_m"), std::string::npos);
  o = GroundOptions();
  o.sigma_height_m = -1.0;
  EXPECT_NE(test::CheckError(o).find("ground.sigma_height_m"), std::string::npos);
  EXPECT_EQ(test::CheckError(GroundOptions()), "");
}

}  // namespace
}  // namespace lhmap::pipeline
