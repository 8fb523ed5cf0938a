#include "lhmap/pipeline/ground.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <tuple>

#include "lhmap/core/config.h"
#include "lhmap/pipeline/statistics.h"

namespace lhmap::pipeline {
namespace {

constexpr double kDegToRad = M_PI / 180.0;
// The RANSAC's generator seed: fixed, so that an estimate's plane does not change between runs.
constexpr unsigned kRansacSeed = 20261224u;

// The points inside the radius around the camera's foot point and the window below the camera,
// sorted.
std::vector<Eigen::Vector3d> Candidates(const GroundOptions& o,
                                        const std::vector<Eigen::Vector3f>& points_in_cam) {
  const Eigen::Vector3d up = o.CameraUp();
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3f& pf : points_in_cam) {
    const Eigen::Vector3d p = pf.cast<double>();
    const double along = p.dot(up);  // negative below the camera
    if (std::abs(along + o.height_m) > o.window_m) continue;
    if ((p - along * up).norm() > o.radius_m) continue;
    out.push_back(p);
  }
  // In a fixed order (lexicographic), so that the RANSAC's samples and the sums do not depend on
  // the map's point order (an LHMap file of version 3 stores another than version 2).
  std::sort(out.begin(), out.end(), [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::tie(a.x(), a.y(), a.z()) < std::tie(b.x(), b.y(), b.z());
  });
  return out;
}

int CountWithin(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& normal,
                double offset, double inlier_m) {
  int n = 0;
  for (const Eigen::Vector3d& p : points) n += std::abs(normal.dot(p) + offset) < inlier_m;
  return n;
}

// Least squares: the plane through the inliers' centroid normal to their least spread.
bool FitInliers(const std::vector<Eigen::Vector3d>& points, double inlier_m,
                Eigen::Vector3d* normal, double* offset, int* inliers) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::vector<const Eigen::Vector3d*> kept;
  for (const Eigen::Vector3d& p : points) {
    if (std::abs(normal->dot(p) + *offset) >= inlier_m) continue;
    kept.push_back(&p);
    sum += p;
  }
  if (kept.size() < 3) return false;
  const Eigen::Vector3d mean = sum / static_cast<double>(kept.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d* p : kept) scatter += (*p - mean) * (*p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  Eigen::Vector3d n = eig.eigenvectors().col(0);  // smallest eigenvalue first
  if (n.dot(*normal) < 0.0) n = -n;
  *normal = n;
  *offset = -n.dot(mean);
  *inliers = static_cast<int>(kept.size());
  return true;
}

}  // namespace

void GroundOptions::Check() const {
  if (camera_up.size() != 3 || !std::isfinite(camera_up[0]) || !std::isfinite(camera_up[1]) ||
      !std::isfinite(camera_up[2]) ||
      Eigen::Vector3d(camera_up[0], camera_up[1], camera_up[2]).norm() < 1e-6) {
    throw std::invalid_argument(
        "ground.camera_up must be 3 finite numbers, not all 0 (the road's upward normal in the "
        "camera frame, e.g. [0, -1, 0])");
  }
  CheckInRange("ground.height_m", height_m, 0.0, 100.0);
  CheckInRange("ground.radius_m", radius_m, 0.1, 100.0);
  CheckInRange("ground.window_m", window_m, 0.01, 100.0);
  CheckInRange("ground.inlier_m", inlier_m, 1e-4, 10.0);
  CheckInRange("ground.ransac_iterations", ransac_iterations, 1, 100000);
  CheckInRange("ground.min_inliers", min_inliers, 3, 100000000);
  CheckInRange("ground.max_tilt_deg", max_tilt_deg, 0.0, 90.0);
  CheckInRange("ground.tilt_tolerance_deg", tilt_tolerance_deg, 0.0, 90.0);
  CheckInRange("ground.sigma_height_m", sigma_height_m, 1e-4, 100.0);
  CheckInRange("ground.sigma_tilt_deg", sigma_tilt_deg, 1e-3, 90.0);
}

Eigen::Vector3d GroundOptions::CameraUp() const {
  return Eigen::Vector3d(camera_up[0], camera_up[1], camera_up[2]).normalized();
}

std::optional<GroundPlane> FitGroundPlane(const GroundOptions& options,
                                          const std::vector<Eigen::Vector3f>& points_in_cam) {
  const std::vector<Eigen::Vector3d> points = Candidates(options, points_in_cam);
  GroundPlane plane;
  plane.candidates = static_cast<int>(points.size());
  if (plane.candidates < options.min_inliers) return std::nullopt;
  // RANSAC over 3-point samples whose plane is within max_tilt_deg of camera_up.
  const Eigen::Vector3d up = options.CameraUp();
  const double min_cos = std::cos(options.max_tilt_deg * kDegToRad);
  // mt19937's output is the same everywhere (a distribution's is not): the same points give the
  // same plane under any standard library.
  std::mt19937 rng(kRansacSeed);
  auto pick = [&rng, n = static_cast<uint64_t>(points.size())] {
    return static_cast<size_t>(static_cast<uint64_t>(rng()) % n);
  };
  Eigen::Vector3d best_normal = Eigen::Vector3d::Zero();
  double best_offset = 0.0;
  int best_count = 0;
  for (int it = 0; it < options.ransac_iterations; ++it) {
    const Eigen::Vector3d& a = points[pick()];
    const Eigen::Vector3d& b = points[pick()];
    const Eigen::Vector3d& c = points[pick()];
    Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() < 1e-9) continue;
    n.normalize();
    if (n.dot(up) < 0.0) n = -n;
    if (n.dot(up) < min_cos) continue;
    const int count = CountWithin(points, n, -n.dot(a), options.inlier_m);
    if (count > best_count) {
      best_count = count;
      best_normal = n;
      best_offset = -n.dot(a);
    }
  }
  if (best_count < options.min_inliers) return std::nullopt;
  // Least squares over the inliers, twice (the refit's inliers may differ).
  Eigen::Vector3d normal = best_normal;
  double offset = best_offset;
  int inliers = 0;
  for (int round = 0; round < 2; ++round) {
    if (!FitInliers(points, options.inlier_m, &normal, &offset, &inliers)) return std::nullopt;
  }
  if (inliers < options.min_inliers || normal.dot(up) < min_cos) return std::nullopt;
  plane.normal = normal;
  plane.distance_m = offset;
  plane.inliers = inliers;
  return plane;
}

Rigid3d SnapToGround(const GroundOptions& options, const GroundPlane& plane,
                     const Rigid3d& cam_from_map, TiltSource tilt_source) {
  // p' = turn * p takes the plane's normal to within the tolerance of camera_up, about the axis
  // across both; rotating about the camera centre keeps the height, which the shift along the
  // turned normal then sets: a plane point ends at -height_m along it.
  const Eigen::Vector3d up = options.CameraUp();
  const Eigen::AngleAxisd full(Eigen::Quaterniond::FromTwoVectors(plane.normal, up));
  const double tolerance_deg = tilt_source == TiltSource::kSolve ? options.tilt_tolerance_deg : 0.0;
  const double excess = full.angle() - tolerance_deg * kDegToRad;
  const Eigen::Quaterniond turn = excess > 0.0
                                      ? Eigen::Quaterniond(Eigen::AngleAxisd(excess, full.axis()))
                                      : Eigen::Quaterniond::Identity();
  const Eigen::Vector3d normal = turn * plane.normal;
  const Rigid3d turned(turn, Eigen::Vector3d::Zero());
  const Rigid3d lifted(Eigen::Quaterniond::Identity(),
                       -(options.height_m - plane.distance_m) * normal);
  return lifted * turned * cam_from_map;
}

Matrix6d AddGroundInformation(const GroundOptions& options, const Matrix6d& covariance) {
  const Eigen::Vector3d up = options.CameraUp();
  const Eigen::Vector3d a = up.unitOrthogonal(), b = up.cross(a);
  // Rows: the two tilts (rotation about axes across the normal) and the height (translation
  // along it), each over its sigma.
  Eigen::Matrix<double, 3, 6> h = Eigen::Matrix<double, 3, 6>::Zero();
  const double sr = options.sigma_tilt_deg * kDegToRad;
  h.block<1, 3>(0, 0) = a.transpose() / sr;
  h.block<1, 3>(1, 0) = b.transpose() / sr;
  h.block<1, 3>(2, 3) = up.transpose() / options.sigma_height_m;
  // Information form: (cov^-1 + h^T h)^-1, via the Woodbury identity so that a singular or huge
  // covariance needs no inverse: cov - cov h^T (I + h cov h^T)^-1 h cov.
  const Eigen::Matrix<double, 6, 3> ch = covariance * h.transpose();
  const Eigen::Matrix3d s = Eigen::Matrix3d::Identity() + h * ch;
  Matrix6d out = covariance - ch * s.ldlt().solve(ch.transpose());
  return 0.5 * (out + out.transpose());
}

CropOptions GroundCrop(const GroundOptions& options, const Rigid3d& cam_from_velo) {
  // The bounding box, in the LiDAR frame, of the cylinder below the camera that Candidates keeps,
  // with a margin for an estimate tilted by up to max_tilt_deg plus 5 degrees.
  const Eigen::Vector3d up = options.CameraUp();
  const Eigen::Vector3d a = up.unitOrthogonal(), b = up.cross(a);
  const double margin = options.radius_m * std::sin((options.max_tilt_deg + 5.0) * kDegToRad) + 0.5;
  const Rigid3d velo_from_cam = cam_from_velo.Inverse();
  Eigen::AlignedBox3d box;
  for (const double sa : {-1.0, 1.0}) {
    for (const double sb : {-1.0, 1.0}) {
      for (const double sh : {-1.0, 1.0}) {
        const Eigen::Vector3d corner = sa * (options.radius_m + margin) * a +
                                       sb * (options.radius_m + margin) * b -
                                       (options.height_m + sh * (options.window_m + margin)) * up;
        box.extend(velo_from_cam * corner);
      }
    }
  }
  CropOptions crop;
  crop.x_min_m = box.min().x();
  crop.x_max_m = box.max().x();
  crop.y_min_m = box.min().y();
  crop.y_max_m = box.max().y();
  crop.z_min_m = box.min().z();
  crop.z_max_m = box.max().z();
  return crop;
}

namespace {

// One round of CalibrateGround: the planes at the given poses with `options`' guess.
GroundCalibration CalibrationRound(const GroundOptions& options, const MapIndex& index,
                                   const std::vector<Rigid3d>& cam_from_map,
                                   const Rigid3d& cam_from_velo) {
  const CropOptions crop = GroundCrop(options, cam_from_velo);
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3d> normals;
  std::vector<double> heights;
  Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero();
  GroundCalibration c;
  for (const Rigid3d& pose : cam_from_map) {
    index.Crop(cam_from_velo.Inverse() * pose, cam_from_velo, crop, &points, nullptr);
    const std::optional<GroundPlane> plane = FitGroundPlane(options, points);
    if (!plane) {
      ++c.frames_without;
      continue;
    }
    normals.push_back(plane->normal);
    normal_sum += plane->normal;
    heights.push_back(plane->distance_m);
  }
  c.frames = static_cast<int>(normals.size());
  if (c.frames == 0) return c;
  c.camera_up = normal_sum.normalized();
  c.height_m = Mean(heights);
  double var_h = 0.0, var_tilt = 0.0;
  for (int i = 0; i < c.frames; ++i) {
    var_h += (heights[i] - c.height_m) * (heights[i] - c.height_m);
    const double tilt = std::acos(std::min(1.0, normals[i].dot(c.camera_up)));
    var_tilt += tilt * tilt;
  }
  c.sd_height_m = std::sqrt(var_h / c.frames);
  c.sd_tilt_deg = std::sqrt(var_tilt / c.frames) / kDegToRad;
  return c;
}

}  // namespace

GroundCalibration CalibrateGround(const GroundOptions& options, const PointMap& map,
                                  const std::vector<Rigid3d>& cam_from_map,
                                  const Rigid3d& cam_from_velo) {
  options.Check();
  const MapIndex index(map);
  GroundCalibration first = CalibrationRound(options, index, cam_from_map, cam_from_velo);
  if (first.frames == 0) {
    throw std::invalid_argument(
        "calibrate-ground: no frame has a road plane below the camera (ground.height_m " +
        std::to_string(options.height_m) + " m +- ground.window_m " +
        std::to_string(options.window_m) + " m, within ground.radius_m " +
        std::to_string(options.radius_m) + " m): check the map, the poses and the first guess");
  }
  GroundOptions refined = options;
  refined.camera_up = {first.camera_up.x(), first.camera_up.y(), first.camera_up.z()};
  refined.height_m = first.height_m;
  GroundCalibration second = CalibrationRound(refined, index, cam_from_map, cam_from_velo);
  return second.frames > 0 ? second : first;
}

}  // namespace lhmap::pipeline
