// The road below the camera as a constraint (docs/localizer.md, "The ground step"): a camera on a
// car rides at a fixed height above the road and at a fixed tilt to it. The map holds the road, so
// at an estimate the plane fitted to the map's points below the camera tells how far the estimate's
// height, pitch and roll are from the rig's; the step turns and lifts the estimate to the rig's
// values and leaves its heading and its position along the road as they were. The rig's values
// come from frames with known poses (CalibrateGround, `lhmap calibrate-ground`). YAML section
// `ground`.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/core/point_map.h"

namespace lhmap::pipeline {

struct GroundOptions {
  bool enabled = false;
  /// After every pass as well (the next pass starts from the corrected estimate); false: after
  /// the last pass only (measured better on real frames: docs/training.md, "The ground step").
  bool after_every_pass = false;
  /// The road's upward normal in the camera frame (x right, y down, z forward; normalised on use)
  /// and the camera centre's height above the road: the rig's, from CalibrateGround.
  std::vector<double> camera_up = {0.0, -1.0, 0.0};
  double height_m = 1.65;
  /// The map's points used: within radius_m of the camera's foot point along the road, and within
  /// window_m of height_m below the camera.
  double radius_m = 3.0;
  double window_m = 0.6;
  double inlier_m = 0.03;       // RANSAC: a point this near a plane supports it
  int ransac_iterations = 200;  // fixed seed: the same points give the same plane
  int min_inliers = 20;         // fewer: no plane, the estimate is kept
  double max_tilt_deg = 5.0;    // a plane tilted further from camera_up is not the road
  /// How far the tilt to the plane of an estimate from a solve may lie from camera_up and be
  /// kept: the rig's own tilt to the road changes this much between places (braking, camber;
  /// CalibrateGround's sd_tilt_deg), so within it the plane cannot tell that a tilt the image's
  /// correspondences gave is wrong. Beyond it the estimate is turned onto the tolerance's edge,
  /// the least turn that takes it within. An estimate without a solve of its own (a held pass's,
  /// the network's direct pose) is turned to camera_up whole: its tilt is no evidence. 0: every
  /// estimate turned to camera_up whole.
  double tilt_tolerance_deg = 0.0;
  /// The rig's spread about its values (CalibrateGround's), as the information the step adds to
  /// the result's covariance.
  double sigma_height_m = 0.01;
  double sigma_tilt_deg = 0.15;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("enabled", enabled);
    v("after_every_pass", after_every_pass);
    v("camera_up", camera_up);
    v("height_m", height_m);
    v("radius_m", radius_m);
    v("window_m", window_m);
    v("inlier_m", inlier_m);
    v("ransac_iterations", ransac_iterations);
    v("min_inliers", min_inliers);
    v("max_tilt_deg", max_tilt_deg);
    v("tilt_tolerance_deg", tilt_tolerance_deg);
    v("sigma_height_m", sigma_height_m);
    v("sigma_tilt_deg", sigma_tilt_deg);
  }
  void Check() const;
  Eigen::Vector3d CameraUp() const;  // camera_up, normalised
};

/// A plane in the camera frame: the points p with normal . p + distance_m = 0, `normal` the unit
/// upward normal (towards the camera), so distance_m is the camera's height above it.
struct GroundPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  double distance_m = 0.0;
  int inliers = 0;
  int candidates = 0;  // points inside the radius and the height window
};

/// The road plane fitted to `points_in_cam` (a map's points in the camera frame at an estimate):
/// RANSAC over the points inside the radius and window, then least squares over its inliers.
/// nullopt with fewer than min_inliers inliers or no plane within max_tilt_deg of camera_up. The
/// RANSAC's seed is fixed and it samples the points in a sorted order: the same points give the
/// same plane, in whatever order they come.
std::optional<GroundPlane> FitGroundPlane(const GroundOptions& options,
                                          const std::vector<Eigen::Vector3f>& points_in_cam);

/// Whose tilt `cam_from_map` carries: a solve's (the image's correspondences') or none of its own.
enum class TiltSource { kSolve, kNone };

/// `cam_from_map` turned by the least rotation that takes `plane`'s normal to camera_up (from a
/// solve: to within tilt_tolerance_deg of it) and moved along the turned normal to height_m above
/// the plane: heading and position along the road stay.
Rigid3d SnapToGround(const GroundOptions& options, const GroundPlane& plane,
                     const Rigid3d& cam_from_map, TiltSource tilt_source);

/// `covariance` (docs/conventions.md's tangent: [rotation rad, translation m], a left increment)
/// with the ground's information added: the two tilts by sigma_tilt_deg, the height by
/// sigma_height_m.
Matrix6d AddGroundInformation(const GroundOptions& options, const Matrix6d& covariance);

/// The crop box (LiDAR frame) that holds every point FitGroundPlane could use, for MapIndex::Crop.
CropOptions GroundCrop(const GroundOptions& options, const Rigid3d& cam_from_velo);

/// The rig's values from frames with known poses: the mean of the per-frame planes' normals and
/// heights, and their spreads.
struct GroundCalibration {
  Eigen::Vector3d camera_up = Eigen::Vector3d::Zero();
  double height_m = 0.0;
  double sd_height_m = 0.0;  // of the frames' heights
  double sd_tilt_deg = 0.0;  // RMS angle of the frames' normals to camera_up
  int frames = 0;            // frames with a plane
  int frames_without = 0;    // frames where no plane was found
};

/// `options`' camera_up and height_m are the first guess (the window is centred on it); the fit is
/// run twice, the second time from the first's mean. Throws std::invalid_argument when no frame
/// has a plane.
GroundCalibration CalibrateGround(const GroundOptions& options, const PointMap& map,
                                  const std::vector<Rigid3d>& cam_from_map,
                                  const Rigid3d& cam_from_velo);

}  // namespace lhmap::pipeline
