#include "lhmap/solver/posegraph_demo.h"

#include <ceres/ceres.h>

#include <chrono>
#include <cmath>
#include <random>
#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/relocalization_factor.h"

namespace lhmap {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

// Body frame: x forward, y left, z up. The camera looks forward: cam z = body x, cam x = -body y,
// cam y = -body z, mounted 1.6 m up.
Rigid3d DemoBodyFromCam() {
  Eigen::Matrix3d r;
  r << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0.3, 0.0, 1.6));
}

// A closed drive around a rectangle with rounded corners, one keyframe every step_m: straights of
// 30% and 20% of the perimeter, the rest in four quarter circles; heading integrated from
// curvature.
std::vector<Rigid3d> RectangleDrive(int num_poses, double step_m) {
  const double perimeter = num_poses * step_m;
  const double width = 0.3 * perimeter, height = 0.2 * perimeter;
  const double arc = (perimeter - 2.0 * (width + height)) / 4.0;
  const double curvature = 0.5 * M_PI / arc;
  const std::pair<double, double> segments[8] = {
      {width, 0.0}, {arc, curvature}, {height, 0.0}, {arc, curvature},
      {width, 0.0}, {arc, curvature}, {height, 0.0}, {arc, curvature}};
  auto curvature_at = [&](double s) {
    for (const auto& [length, k] : segments) {
      if (s < length) return k;
      s -= length;
    }
    return curvature;
  };
  std::vector<Rigid3d> poses;
  Eigen::Vector2d position(0.0, 0.0);
  double heading = 0.0;
  for (int i = 0; i < num_poses; ++i) {
    poses.emplace_back(Eigen::Quaterniond(Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitZ())),
                       Eigen::Vector3d(position.x(), position.y(), 0.0));
    const double dheading = step_m * curvature_at((i + 0.5) * step_m);
    position += step_m * Eigen::Vector2d(std::cos(heading + 0.5 * dheading),
                                         std::sin(heading + 0.5 * dheading));
    heading += dheading;
  }
  return poses;
}

Rigid3d RandomPerturbation(std::mt19937_64& rng, double sigma_m, double sigma_rad) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d dtheta(sigma_rad * n(rng), sigma_rad * n(rng), sigma_rad * n(rng));
  const Eigen::Vector3d dt(sigma_m * n(rng), sigma_m * n(rng), sigma_m * n(rng));
  return Rigid3d(RotationVectorToQuaternion(dtheta), dt);
}

}  // namespace

void PoseGraphDemoOptions::Check() const {
  CheckInRange("num_poses", num_poses, 10, 1e6);
  CheckPositive("step_m", step_m);
  CheckInRange("odometry_sigma_m", odometry_sigma_m, 1e-6, 10);
  CheckInRange("odometry_sigma_deg", odometry_sigma_deg, 1e-6, 10);
  CheckInRange("odometry_yaw_bias_deg", odometry_yaw_bias_deg, -10, 10);
  CheckInRange("relocalization_every", relocalization_every, 0, 1e6);
  CheckInRange("relocalization_sigma_m", relocalization_sigma_m, 1e-6, 100);
  CheckInRange("relocalization_sigma_deg", relocalization_sigma_deg, 1e-6, 90);
  CheckInRange("relocalization_outlier_rate", relocalization_outlier_rate, 0, 1);
  CheckInRange("huber_scale", huber_scale, 0, 1e6);
  CheckInRange("max_iterations", max_iterations, 1, 10000);
}

double AbsoluteTrajectoryError(const std::vector<Rigid3d>& estimate,
                               const std::vector<Rigid3d>& ground_truth) {
  if (estimate.size() != ground_truth.size() || estimate.empty()) {
    throw std::invalid_argument("ATE needs two trajectories of the same, non-zero length");
  }
  double sum = 0.0;
  for (size_t i = 0; i < estimate.size(); ++i) {
    sum += (estimate[i].translation - ground_truth[i].translation).squaredNorm();
  }
  return std::sqrt(sum / static_cast<double>(estimate.size()));
}

PoseGraphDemoResult RunPoseGraphDemo(const PoseGraphDemoOptions& options) {
  options.Check();
  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  PoseGraphDemoResult result;
  result.gt_map_from_body = RectangleDrive(options.num_poses, options.step_m);
  const auto& gt = result.gt_map_from_body;
  const Rigid3d body_from_cam = DemoBodyFromCam();

  // Odometry: true relative motion, a yaw bias and noise; dead reckoning from the true first pose.
  const Rigid3d bias(Eigen::Quaterniond(Eigen::AngleAxisd(options.odometry_yaw_bias_deg * kDegToRad,
                                                          Eigen::Vector3d::UnitZ())),
                     Eigen::Vector3d::Zero());
  std::vector<Rigid3d> odometry;  // bi_from_bj for j = i + 1
  result.odometry_map_from_body.push_back(gt[0]);
  for (size_t i = 0; i + 1 < gt.size(); ++i) {
    const Rigid3d true_step = gt[i].Inverse() * gt[i + 1];
    odometry.push_back(
        true_step * bias *
        RandomPerturbation(rng, options.odometry_sigma_m, options.odometry_sigma_deg * kDegToRad));
    result.odometry_map_from_body.push_back(result.odometry_map_from_body.back() * odometry.back());
  }

  std::vector<PoseBlock> blocks;
  for (const Rigid3d& p : result.odometry_map_from_body) blocks.push_back(ToPoseBlock(p));
  ceres::Problem problem;
  Vector6d odo_sigma;
  odo_sigma << Eigen::Vector3d::Constant(options.odometry_sigma_deg * kDegToRad),
      Eigen::Vector3d::Constant(options.odometry_sigma_m);
  const Matrix6d odo_sqrt_info = odo_sigma.cwiseInverse().asDiagonal();
  for (size_t i = 0; i < odometry.size(); ++i) {
    problem.AddResidualBlock(RelativePoseError::Create(odometry[i], odo_sqrt_info), nullptr,
                             blocks[i].data(), blocks[i + 1].data());
  }

  // Relocalization: lhmap's cam_from_map with the noise its covariance states, some outliers.
  Vector6d reloc_sigma;
  reloc_sigma << Eigen::Vector3d::Constant(options.relocalization_sigma_deg * kDegToRad),
      Eigen::Vector3d::Constant(options.relocalization_sigma_m);
  RelocalizationFactorOptions factor_options;
  factor_options.body_from_cam = body_from_cam;
  factor_options.huber_scale = options.huber_scale;
  for (int i = options.relocalization_every;
       options.relocalization_every > 0 && i < options.num_poses;
       i += options.relocalization_every) {
    const Rigid3d gt_cam_from_map = (gt[i] * body_from_cam).Inverse();
    RelocalizationMeasurement m;
    m.covariance = reloc_sigma.cwiseAbs2().asDiagonal();
    m.cam_from_map = RandomPerturbation(rng, options.relocalization_sigma_m,
                                        options.relocalization_sigma_deg * kDegToRad) *
                     gt_cam_from_map;
    if (uniform(rng) < options.relocalization_outlier_rate) {
      std::normal_distribution<double> n(0.0, 1.0);
      const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
      m.cam_from_map.translation += (5.0 + 5.0 * uniform(rng)) * dir;
      ++result.num_outliers;
    }
    AddRelocalizationFactor(&problem, blocks[i].data(), m, factor_options);
    ++result.num_relocalizations;
  }
  for (auto& b : blocks) problem.SetManifold(b.data(), NewPoseManifold());
  problem.SetParameterBlockConstant(blocks[0].data());

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  const auto t0 = std::chrono::steady_clock::now();
  ceres::Solve(solver_options, &problem, &summary);
  result.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.iterations = static_cast<int>(summary.iterations.size()) - 1;
  result.converged = summary.termination_type == ceres::CONVERGENCE;
  if (!summary.IsSolutionUsable())
    throw std::runtime_error("pose graph solve failed: " + summary.message);

  for (const auto& b : blocks) result.optimized_map_from_body.push_back(FromPoseBlock(b.data()));
  result.ate_odometry_m = AbsoluteTrajectoryError(result.odometry_map_from_body, gt);
  result.ate_optimized_m = AbsoluteTrajectoryError(result.optimized_map_from_body, gt);
  return result;
}

}  // namespace lhmap
