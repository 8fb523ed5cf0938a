#include "lhmap/solver/refine.h"

#include <gtest/gtest.h>

#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/posegraph_demo.h"
#include "lhmap/solver/synthetic.h"
#include "test_util.h"

namespace lhmap {
namespace {

// Named tolerances: with 1-3 px noise on 1000+ points at 5-60 m, the pose is recovered to a few cm
// and a few hundredths of a degree.
constexpr double kRecoveredTranslationM = 0.05;
constexpr double kRecoveredRotationDeg = 0.1;
constexpr double kCovarianceFactor = 2.0;

struct Case {
  double noise_px, outlier_rate;
};

class RefineRecovery : public ::testing::TestWithParam<Case> {};

TEST_P(RefineRecovery, FromStartsWithinTwoMetresAndTenDegrees) {
  const Case c = GetParam();
  std::mt19937_64 rng(100 + static_cast<int>(100 * c.outlier_rate));
  RefinerOptions options;
  for (int trial = 0; trial < 5; ++trial) {
    const SyntheticProblem p = MakeSyntheticProblem(rng, 2000, c.noise_px, c.outlier_rate);
    // Perturbations on both sides: in the camera frame (left) and in the map frame (right).
    for (bool left : {true, false}) {
      const Rigid3d start =
          left ? PerturbPose(rng, p.gt_cam_from_map, 2.0, 10.0)
               : (PerturbPose(rng, p.gt_cam_from_map.Inverse(), 2.0, 10.0)).Inverse();
      Rigid3d estimate = start;
      Matrix6d covariance;
      const RefinementSummary s =
          RefinePose(options, p.camera, p.correspondences, PosePrior{}, &estimate, &covariance);
      ASSERT_TRUE(s.success) << s.reason;
      const PoseError e = ComputePoseError(estimate, p.gt_cam_from_map);
      EXPECT_LT(e.translation_m, kRecoveredTranslationM) << "trial " << trial << " left " << left;
      EXPECT_LT(e.rotation_deg, kRecoveredRotationDeg) << "trial " << trial << " left " << left;
      // Inliers under the threshold t: a fraction 1 - exp(-t^2 / (2 sigma^2)) of the true inliers.
      const double t = options.loss_scale_px;
      const double expected_inliers = (1.0 - c.outlier_rate) * 2000 *
                                      (1.0 - std::exp(-t * t / (2.0 * c.noise_px * c.noise_px)));
      EXPECT_GT(s.num_inliers, 0.8 * expected_inliers);
      EXPECT_LE(s.final_cost, s.initial_cost);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(NoiseAndOutliers, RefineRecovery,
                         ::testing::Values(Case{1.0, 0.0}, Case{2.0, 0.2}, Case{3.0, 0.5}),
                         [](const ::testing::TestParamInfo<Case>& info) {
                           return "noise" + std::to_string(static_cast<int>(info.param.noise_px)) +
                                  "px_outliers" +
                                  std::to_string(static_cast<int>(100 * info.param.outlier_rate));
                         });

// The coarse annealing stages see every other correspondence (annealing_max_points); a point
// left out of them that the coarse solution puts behind the camera must not fail the last stage
// (it did, as "Residual and Jacobian evaluation failed", in about 1 frame of 1000).
TEST(RefinePose, PointsThatTheCoarseStagesPutBehindTheCameraAreDropped) {
  std::mt19937_64 rng(7);
  SyntheticProblem p = MakeSyntheticProblem(rng, 2000, 1.0, 0.0);
  // The start lies 1.5 m behind the truth: points 1-1.4 m ahead of the start camera lie behind
  // the true one. Ten of them, at odd indices (outside the coarse subset), aimed at random pixels.
  const Rigid3d start(p.gt_cam_from_map.rotation,
                      p.gt_cam_from_map.translation + Eigen::Vector3d(0.0, 0.0, 1.5));
  const Rigid3d map_from_start = start.Inverse();
  std::uniform_real_distribution<double> near(1.0, 1.4), side(-0.3, 0.3);
  std::uniform_real_distribution<double> u(0.0, p.camera.width), v(0.0, p.camera.height);
  for (int k = 0; k < 10; ++k) {
    Correspondence& c = p.correspondences[2 * (50 * k) + 1];
    c.point_in_map = map_from_start * Eigen::Vector3d(side(rng), side(rng), near(rng));
    c.target_px = Eigen::Vector2d(u(rng), v(rng));
  }
  RefinerOptions options;
  options.annealing_max_points = 1000;  // every other correspondence before the last stage
  Rigid3d estimate = start;
  const RefinementSummary s =
      RefinePose(options, p.camera, p.correspondences, PosePrior{}, &estimate, nullptr);
  ASSERT_TRUE(s.success) << s.reason;
  const PoseError e = ComputePoseError(estimate, p.gt_cam_from_map);
  EXPECT_LT(e.translation_m, kRecoveredTranslationM);
  EXPECT_LT(e.rotation_deg, kRecoveredRotationDeg);
  EXPECT_LE(s.num_correspondences, 2000 - 10);
}

TEST(RefinePose, HeatWeightsThatDownWeightOutliersHelp) {
  std::mt19937_64 rng(7);
  double err_plain = 0, err_weighted = 0;
  RefinerOptions options;
  options.loss = "huber";  // a soft loss leaves room for the weights to matter
  for (int trial = 0; trial < 5; ++trial) {
    SyntheticProblem p = MakeSyntheticProblem(rng, 1000, 2.0, 0.4, 0.05);
    const Rigid3d start = PerturbPose(rng, p.gt_cam_from_map, 1.0, 5.0);
    Rigid3d weighted = start, plain = start;
    ASSERT_TRUE(RefinePose(options, p.camera, p.correspondences, {}, &weighted, nullptr).success);
    for (auto& c : p.correspondences) c.weight = 1.0;
    ASSERT_TRUE(RefinePose(options, p.camera, p.correspondences, {}, &plain, nullptr).success);
    err_weighted += ComputePoseError(weighted, p.gt_cam_from_map).translation_m;
    err_plain += ComputePoseError(plain, p.gt_cam_from_map).translation_m;
  }
  EXPECT_LT(err_weighted, err_plain);
}

TEST(RefinePose, APriorAloneReturnsThePrior) {
  std::mt19937_64 rng(8);
  RefinerOptions options;
  options.min_correspondences = 0;
  PosePrior prior;
  prior.cam_from_map = test::RandomRigid(rng);
  Vector6d sigma;
  sigma << 0.01, 0.02, 0.03, 0.1, 0.2, 0.3;
  prior.sqrt_information = sigma.cwiseInverse().asDiagonal();
  Rigid3d estimate = test::RandomRigid(rng, 0.5) * prior.cam_from_map;
  Matrix6d covariance;
  const RefinementSummary s = RefinePose(options, PinholeCamera(500, 500, 320, 240, 640, 480), {},
                                         prior, &estimate, &covariance);
  ASSERT_TRUE(s.success) << s.reason;
  EXPECT_LT(TranslationDistance(estimate, prior.cam_from_map), 1e-8);
  EXPECT_LT(RotationAngle(estimate, prior.cam_from_map), 1e-8);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(covariance(k, k), sigma(k) * sigma(k), 1e-9);
}

TEST(RefinePose, DegenerateInputsFailWithAReason) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  RefinerOptions options;
  Rigid3d pose;
  // Three points: below min_correspondences.
  std::vector<Correspondence> three = {
      {{0, 0, 10}, {320, 240}, 1}, {{1, 0, 10}, {370, 240}, 1}, {{0, 1, 10}, {320, 290}, 1}};
  RefinementSummary s = RefinePose(options, cam, three, {}, &pose, nullptr);
  EXPECT_FALSE(s.success);
  EXPECT_NE(s.reason.find("too few correspondences: 3"), std::string::npos) << s.reason;
  // Collinear points constrain no rotation about their line.
  std::vector<Correspondence> collinear;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d X(0.2 * i - 2.0, 0.0, 10.0);
    collinear.push_back({X, cam.Project(X), 1.0});
  }
  Matrix6d covariance;
  s = RefinePose(options, cam, collinear, {}, &pose, &covariance);
  EXPECT_FALSE(s.success);
  EXPECT_NE(s.reason.find("degenerate"), std::string::npos) << s.reason;
  // NaN in the input.
  std::vector<Correspondence> with_nan = collinear;
  with_nan[5].target_px.x() = std::numeric_limits<double>::quiet_NaN();
  s = RefinePose(options, cam, with_nan, {}, &pose, nullptr);
  EXPECT_FALSE(s.success);
  EXPECT_NE(s.reason.find("correspondence 5 has a NaN"), std::string::npos) << s.reason;
  Rigid3d nan_pose;
  nan_pose.translation.x() = std::numeric_limits<double>::quiet_NaN();
  s = RefinePose(options, cam, collinear, {}, &nan_pose, nullptr);
  EXPECT_FALSE(s.success);
  EXPECT_NE(s.reason.find("initial cam_from_map is not finite"), std::string::npos);
  // Points behind the camera do not count.
  std::vector<Correspondence> behind = collinear;
  for (auto& c : behind) c.point_in_map.z() = -10.0;
  s = RefinePose(options, cam, behind, {}, &pose, nullptr);
  EXPECT_FALSE(s.success);
  EXPECT_NE(s.reason.find("in front of the camera"), std::string::npos);
  // Bad options throw.
  options.loss_scale_px = -1;
  EXPECT_THROW(RefinePose(options, cam, collinear, {}, &pose, nullptr), std::invalid_argument);
}

TEST(RefinePose, CovarianceMatchesTheEmpiricalSpread) {
  std::mt19937_64 rng(9);
  constexpr int kSamples = 200;
  constexpr double kNoisePx = 1.0;
  const SyntheticProblem base = MakeSyntheticProblem(rng, 60, 0.0, 0.0);
  RefinerOptions options;
  options.loss = "none";
  options.pixel_sigma_px = kNoisePx;
  std::normal_distribution<double> noise(0.0, kNoisePx);
  std::vector<Vector6d> errors;
  Matrix6d predicted = Matrix6d::Zero();
  PoseManifold manifold;
  for (int i = 0; i < kSamples; ++i) {
    std::vector<Correspondence> noisy = base.correspondences;
    for (auto& c : noisy) c.target_px += Eigen::Vector2d(noise(rng), noise(rng));
    Rigid3d estimate = base.gt_cam_from_map;
    Matrix6d covariance;
    ASSERT_TRUE(RefinePose(options, base.camera, noisy, {}, &estimate, &covariance).success);
    const PoseBlock a = ToPoseBlock(estimate), b = ToPoseBlock(base.gt_cam_from_map);
    Vector6d d;
    manifold.Minus(a.data(), b.data(), d.data());
    errors.push_back(d);
    predicted += covariance / kSamples;
  }
  Matrix6d empirical = Matrix6d::Zero();
  for (const auto& d : errors) empirical += d * d.transpose() / kSamples;
  for (int k = 0; k < 6; ++k) {
    EXPECT_LT(empirical(k, k), kCovarianceFactor * predicted(k, k)) << "axis " << k;
    EXPECT_GT(empirical(k, k), predicted(k, k) / kCovarianceFactor) << "axis " << k;
  }
}

TEST(ComputeWeights, Modes) {
  RefinerOptions o;
  const std::vector<double> heat = {1.0, 3.0, 0.0, 2.0};
  o.weighting = "raw";
  EXPECT_EQ(ComputeWeights(o, heat), heat);
  o.weighting = "normalized";
  EXPECT_EQ(ComputeWeights(o, heat), (std::vector<double>{2.0 / 3.0, 2.0, 0.0, 4.0 / 3.0}));
  o.weighting = "top_k";
  o.top_k = 2;
  EXPECT_EQ(ComputeWeights(o, heat), (std::vector<double>{0.0, 1.0, 0.0, 1.0}));
}

TEST(PoseGraphDemo, RelocalizationFactorsReduceTheATE) {
  PoseGraphDemoOptions options;
  options.num_poses = 200;
  const PoseGraphDemoResult r = RunPoseGraphDemo(options);
  EXPECT_GT(r.num_relocalizations, 5);
  EXPECT_GT(r.ate_odometry_m, 1.0);
  EXPECT_LT(r.ate_optimized_m, 0.25 * r.ate_odometry_m);
  EXPECT_LT(r.ate_optimized_m, 0.5);
  options.relocalization_every = 0;
  EXPECT_NEAR(RunPoseGraphDemo(options).ate_optimized_m, r.ate_odometry_m, 1e-3);
}

TEST(PoseGraphDemo, RobustFactorRejectsOutlierRelocalizations) {
  PoseGraphDemoOptions options;
  options.num_poses = 300;
  options.relocalization_every = 10;
  options.relocalization_outlier_rate = 0.3;
  const PoseGraphDemoResult robust = RunPoseGraphDemo(options);
  ASSERT_GT(robust.num_outliers, 0);
  options.huber_scale = 0.0;
  const PoseGraphDemoResult plain = RunPoseGraphDemo(options);
  EXPECT_LT(robust.ate_optimized_m, plain.ate_optimized_m);
}

}  // namespace
}  // namespace lhmap
