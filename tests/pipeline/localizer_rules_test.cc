// The localizer's rules with a scripted network (fake_network.h), no LibTorch: which passes solve,
// the MLP prior, two starts, a solve that runs off, divergence, the edge-alignment gate, the
// status of bad inputs, one network per checkpoint and the grey-image ablation. Built and run in
// the ASan/UBSan tree as well.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "fake_network.h"
#include "lhmap/pipeline/frames.h"
#include "lhmap/pipeline/localizer.h"
#include "test_util.h"

namespace lhmap::pipeline {
namespace {

constexpr double kSolved = 0.03;  // m: a solve of a clean scripted flow lands this near
constexpr double kExact = 1e-12;  // m: the same arithmetic
constexpr double kStreetHalfWidth = 6.0;

Rigid3d Shift(double x, double y, double z) {
  return Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(x, y, z));
}
Rigid3d Yaw(double deg) {
  return Rigid3d(
      Eigen::Quaterniond(Eigen::AngleAxisd(deg * M_PI / 180.0, Eigen::Vector3d::UnitY())),
      Eigen::Vector3d::Zero());
}

// A street in front of the camera at the ground truth (the map frame is that camera's frame):
// two walls and the road, with LiDAR intensity in stripes, a point every 0.25 m.
PointMap StreetMap() {
  PointMap map;
  auto add = [&](double x, double y, double z) {
    map.points.emplace_back(x, y, z);
    map.intensity.push_back(static_cast<int>(std::floor(z / 3.0)) % 2 ? 0.8f : 0.2f);
  };
  for (double z = 2.0; z < 60.0; z += 0.25) {
    for (double y = -3.0; y < 1.6; y += 0.25) {
      add(-kStreetHalfWidth, y, z);
      add(kStreetHalfWidth, y, z);
    }
    for (double x = -kStreetHalfWidth; x < kStreetHalfWidth; x += 0.25) add(x, 1.6, z);
  }
  return map;
}

// KITTI's axes: camera z = LiDAR x, camera x = -LiDAR y, camera y = -LiDAR z.
Rigid3d CamFromVelo() {
  Eigen::Matrix3d r;
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0, -0.08, -0.27));
}

PinholeCamera Camera() {
  PinholeCamera c;
  c.fx = c.fy = 200.0;
  c.cx = 199.5;
  c.cy = 79.5;
  c.width = 400;
  c.height = 160;
  return c;
}

// A textured image of the camera's size (the fake network ignores it; the edge alignment sees it).
cv::Mat Image() {
  cv::Mat grey(Camera().height, Camera().width, CV_8UC1);
  cv::RNG rng(7);
  rng.fill(grey, cv::RNG::UNIFORM, 0, 255);
  cv::GaussianBlur(grey, grey, cv::Size(5, 5), 1.5);
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

LocalizerOptions Options(LocalizerMode mode = LocalizerMode::kHybrid) {
  LocalizerOptions o;
  o.mode = mode;
  o.models = {"fake.ckpt"};
  o.resize_scale = 1.0;
  o.edge_alignment.enabled = false;  // on where a test says so
  return o;
}

class LocalizerRulesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { map_ = new PointMap(StreetMap()); }
  static void TearDownTestSuite() { delete map_; }

  LocalizationResult Run(const LocalizerOptions& o, const std::vector<test::ScriptedStep>& script,
                         const Rigid3d& prior, bool has_coarse_level = true) {
    return RunOn(*map_, nullptr, o, script, prior, has_coarse_level);
  }
  // On `map`, with `edge_layer` (may be null) as the edge alignment's points.
  LocalizationResult RunOn(const PointMap& map, const PointMap* edge_layer,
                           const LocalizerOptions& o, const std::vector<test::ScriptedStep>& script,
                           const Rigid3d& prior, bool has_coarse_level = true) {
    log_ = std::make_shared<test::FakeNetworkLog>();
    Localizer loc(o, test::FakeNetworks(Camera(), script, log_, has_coarse_level), map,
                  CamFromVelo());
    if (edge_layer != nullptr) loc.SetEdgeMap(*edge_layer);
    return loc.Localize(Image(), Camera(), prior);
  }

  // A step whose flow takes the projection's pose `from` to the ground truth (identity).
  static test::ScriptedStep ToTruth(const Rigid3d& from,
                                    const Rigid3d& mlp_correction = Rigid3d()) {
    test::ScriptedStep s;
    s.flow_correction = from.Inverse();
    s.mlp_correction = mlp_correction;
    return s;
  }

  static PointMap* map_;
  std::shared_ptr<test::FakeNetworkLog> log_;
};

PointMap* LocalizerRulesTest::map_ = nullptr;

TEST_F(LocalizerRulesTest, HybridSolvesTheFlowWithTheMlpPoseAsPrior) {
  const Rigid3d prior = Shift(0.6, -0.2, 0.8) * Yaw(2.0);
  const Rigid3d mlp = Shift(-0.3, 0.1, -0.3);
  // Pass 1's flow leads to the truth; later passes' flows say "stay".
  const LocalizationResult r =
      Run(Options(), {ToTruth(prior, mlp), ToTruth(Rigid3d(), mlp)}, prior);
  ASSERT_TRUE(r.success) << r.reason;
  ASSERT_EQ(r.passes.size(), 3u);
  EXPECT_LT(TranslationDistance(r.cam_from_map, Rigid3d()), kSolved);
  for (size_t p = 0; p < 3; ++p) {
    SCOPED_TRACE(p);
    EXPECT_TRUE(r.passes[p].solver_used);
    EXPECT_GT(r.passes[p].correspondences, 1000);
    EXPECT_GT(r.passes[p].inliers, 0.9 * r.passes[p].correspondences);
    const Rigid3d start = p == 0 ? prior : r.passes[p - 1].cam_from_map;
    EXPECT_LT(TranslationDistance(r.passes[p].mlp_cam_from_map, mlp * start), kExact);
  }
  EXPECT_EQ(log_->calls.size(), 3u);
  EXPECT_TRUE(r.covariance.allFinite());
  EXPECT_GT(r.covariance.diagonal().minCoeff(), 0.0);
  EXPECT_EQ(r.status, LocalizationStatus::kOk);
  // ceres: the same flow without the prior lands there too.
  const LocalizationResult c =
      Run(Options(LocalizerMode::kCeres), {ToTruth(prior, mlp), ToTruth(Rigid3d(), mlp)}, prior);
  ASSERT_TRUE(c.success) << c.reason;
  EXPECT_LT(TranslationDistance(c.cam_from_map, Rigid3d()), kSolved);
}

TEST_F(LocalizerRulesTest, MlpModeChainsTheNetworksCorrectionsAndNeverSolves) {
  const Rigid3d prior = Shift(0.5, 0.0, -0.4);
  const Rigid3d step = Shift(-0.1, 0.0, 0.1) * Yaw(0.5);
  LocalizerOptions o = Options(LocalizerMode::kMlp);
  o.edge_alignment.enabled = true;  // never runs in mode mlp
  test::ScriptedStep s;
  s.mlp_correction = step;
  const LocalizationResult r = Run(o, {s}, prior);
  ASSERT_TRUE(r.success) << r.reason;
  ASSERT_EQ(r.passes.size(), 3u);
  EXPECT_LT(TranslationDistance(r.cam_from_map, step * step * step * prior), kExact);
  for (const test::RecordedCall& call : log_->calls) EXPECT_FALSE(call.query.flow);
  for (const PassResult& p : r.passes) {
    EXPECT_FALSE(p.solver_used);
    EXPECT_FALSE(p.edge_alignment_ran);
  }
  // The covariance is the prior's spread: sigma_r^2 (rad) then sigma_t^2 (m).
  const double sr = o.prior_sigma_r_deg * M_PI / 180.0;
  EXPECT_NEAR(r.covariance(0, 0), sr * sr, 1e-15);
  EXPECT_NEAR(r.covariance(5, 5), o.prior_sigma_t_m * o.prior_sigma_t_m, 1e-15);
  EXPECT_EQ(r.covariance(0, 1), 0.0);
}

TEST_F(LocalizerRulesTest, PassesBeforeFirstSolverPassTakeTheMlpPoseAndQueriesFollowThePass) {
  LocalizerOptions o = Options();
  o.first_solver_pass = 3;
  o.coarse_passes = 1;
  o.unrefined_passes = 2;
  o.match_displacement = {6, 5, 4};
  const Rigid3d prior = Shift(0.3, 0.0, 0.2);
  const LocalizationResult r = Run(o, {ToTruth(prior)}, prior);
  ASSERT_EQ(r.passes.size(), 3u) << r.reason;
  ASSERT_EQ(log_->calls.size(), 3u);
  for (int p = 0; p < 3; ++p) {
    SCOPED_TRACE(p);
    EXPECT_EQ(log_->calls[p].query.flow, p == 2);
    EXPECT_EQ(log_->calls[p].query.from_coarse, p == 0);
    EXPECT_EQ(log_->calls[p].query.fine_level, p == 2);
    EXPECT_EQ(log_->calls[p].query.match_displacement, 6 - p);
    EXPECT_EQ(r.passes[p].solver_used, p == 2);
    EXPECT_GT(log_->calls[p].occupied_pixels, 100);
  }
  // The image is set once per frame, at the network's input size.
  ASSERT_EQ(log_->images.size(), 1u);
  EXPECT_EQ(log_->images[0].size(), cv::Size(Camera().width, Camera().height));
  // Coarse passes need a network with a coarse level.
  EXPECT_THROW(Run(o, {ToTruth(prior)}, prior, /*has_coarse_level=*/false), std::invalid_argument);
  o.coarse_passes = 0;
  EXPECT_NO_THROW(Run(o, {ToTruth(prior)}, prior, /*has_coarse_level=*/false));
}

// Pass 1's solve lies 2 m from its MLP pose: pass 2 runs from both, and the start whose solve
// agrees with more of its correspondences goes on.
TEST_F(LocalizerRulesTest, TwoHypothesesKeepThePassTwoStartWhoseSolveAgreesMore) {
  const Rigid3d prior;  // at the truth
  test::ScriptedStep pass1;
  pass1.mlp_correction = Shift(0.1, 0.0, 0.0);
  pass1.flow_correction = Shift(0.0, 0.0, -2.0);  // the solve moves 2 m forward
  test::ScriptedStep clean, noisy;
  noisy.outlier_fraction = 0.6;
  for (const bool mlp_wins : {true, false}) {
    SCOPED_TRACE(mlp_wins);
    // Calls: pass 1, pass 2 from the solve, pass 2 from the MLP pose, pass 3.
    const LocalizationResult r =
        Run(Options(), {pass1, mlp_wins ? noisy : clean, mlp_wins ? clean : noisy, clean}, prior);
    ASSERT_EQ(r.passes.size(), 3u) << r.reason;
    ASSERT_EQ(log_->calls.size(), 4u);
    EXPECT_EQ(r.passes[0].hypotheses, 1);
    EXPECT_GT(TranslationDistance(r.passes[0].cam_from_map, r.passes[0].mlp_cam_from_map), 1.5);
    EXPECT_EQ(r.passes[1].hypotheses, 2);
    EXPECT_EQ(r.passes[1].took_mlp_hypothesis, mlp_wins);
    const Rigid3d kept = mlp_wins ? r.passes[0].mlp_cam_from_map : r.passes[0].cam_from_map;
    EXPECT_LT(TranslationDistance(r.passes[1].cam_from_map, kept), kSolved);
  }
  // Off, or nearer than the threshold: one start.
  LocalizerOptions o = Options();
  o.two_hypotheses = false;
  EXPECT_EQ(Run(o, {pass1, clean}, prior).passes[1].hypotheses, 1);
  EXPECT_EQ(log_->calls.size(), 3u);
  o.two_hypotheses = true;
  o.two_hypotheses_min_distance_m = 3.0;
  EXPECT_EQ(Run(o, {pass1, clean}, prior).passes[1].hypotheses, 1);
}

TEST_F(LocalizerRulesTest, ASolveThatRunsOffIsDroppedAndAnMlpPoseThatDoesDiverges) {
  const Rigid3d prior;
  test::ScriptedStep off;
  off.mlp_correction = Shift(0.0, 0.0, -0.2);
  off.flow_correction = Shift(0.0, 0.0, -7.0);  // 7 m: beyond max_pass_step_m (5)
  test::ScriptedStep stay;
  const LocalizationResult r = Run(Options(), {off, stay}, prior);
  ASSERT_EQ(r.passes.size(), 3u) << r.reason;
  EXPECT_TRUE(r.passes[0].solve_ran_off);
  EXPECT_FALSE(r.passes[0].solver_used);
  EXPECT_LT(TranslationDistance(r.passes[0].cam_from_map, r.passes[0].mlp_cam_from_map), kExact);
  EXPECT_NE(r.status, LocalizationStatus::kDiverged);
  EXPECT_FALSE(r.passes[1].solve_ran_off);
  // The MLP pose moves 7 m as well: the pass's step is beyond reach and the localization stops.
  off.mlp_correction = off.flow_correction;
  const LocalizationResult d = Run(Options(), {off, stay}, prior);
  EXPECT_EQ(d.status, LocalizationStatus::kDiverged);
  EXPECT_FALSE(d.success);
  ASSERT_EQ(d.passes.size(), 1u);
  EXPECT_NE(d.reason.find("diverged"), std::string::npos) << d.reason;
}

TEST_F(LocalizerRulesTest, EdgeAlignmentFollowsOnlyALastSolveThatPassedTheInlierCheck) {
  const Rigid3d prior = Shift(0.2, 0.0, 0.3);
  LocalizerOptions o = Options();
  o.edge_alignment.enabled = true;
  o.min_inlier_ratio = 0.5;
  test::ScriptedStep clean;
  const LocalizationResult good = Run(o, {ToTruth(prior), clean}, prior);
  ASSERT_TRUE(good.success) << good.reason;
  EXPECT_FALSE(good.passes[0].edge_alignment_ran);
  EXPECT_FALSE(good.passes[1].edge_alignment_ran);
  EXPECT_TRUE(good.passes[2].edge_alignment_ran);
  EXPECT_GT(good.passes[2].edge_points, 0);
  EXPECT_LT(TranslationDistance(good.passes[2].before_edge_alignment, Rigid3d()), kSolved);
  EXPECT_LE(ComputePoseError(good.cam_from_map, good.passes[2].before_edge_alignment).translation_m,
            o.edge_alignment.max_step_m);
  // The last solve agrees with too few of its correspondences: flagged, not aligned.
  test::ScriptedStep noisy;
  noisy.outlier_fraction = 0.75;
  const LocalizationResult flagged = Run(o, {ToTruth(prior), clean, noisy}, prior);
  ASSERT_EQ(flagged.passes.size(), 3u) << flagged.reason;
  EXPECT_EQ(flagged.status, LocalizationStatus::kLowInliers) << flagged.reason;
  EXPECT_FALSE(flagged.success);
  EXPECT_FALSE(flagged.passes[2].edge_alignment_ran);
  EXPECT_LT(flagged.passes[2].inliers, o.min_inlier_ratio * flagged.passes[2].correspondences);
  // Disabled: never.
  o.edge_alignment.enabled = false;
  EXPECT_FALSE(Run(o, {ToTruth(prior), clean}, prior).passes[2].edge_alignment_ran);
}

// The map's point order (an LHMap file of version 3 stores another order than version 2) does not
// change the result: the correspondences are thinned in the image's row-major order, the edge
// points too, and the ground's RANSAC samples sorted points, so the same map shuffled gives the
// same poses and covariance, bit for bit.
TEST_F(LocalizerRulesTest, TheResultDoesNotDependOnTheMapsPointOrder) {
  const Rigid3d prior = Shift(0.4, -0.1, 0.5) * Yaw(1.5);
  LocalizerOptions o = Options();
  o.edge_alignment.enabled = true;
  o.max_correspondences = 700;  // thinned: every k-th is kept
  o.ground.enabled = true;
  o.ground.camera_up = {0.0, -1.0, 0.0};
  o.ground.height_m = 1.6;
  test::ScriptedStep noisy = ToTruth(prior);
  noisy.outlier_fraction = 0.2;
  test::ScriptedStep stay;
  stay.outlier_fraction = 0.2;
  const std::vector<size_t> order = test::ShuffledOrder(map_->size(), 14);
  PointMap shuffled;
  shuffled.points = test::Permuted(map_->points, order);
  shuffled.intensity = test::Permuted(map_->intensity, order);
  const LocalizationResult a = RunOn(*map_, nullptr, o, {noisy, stay}, prior);
  const LocalizationResult b = RunOn(shuffled, nullptr, o, {noisy, stay}, prior);
  ASSERT_TRUE(a.success) << a.reason;
  ASSERT_TRUE(a.passes[2].edge_alignment_ran);
  ASSERT_TRUE(a.passes[2].ground_snapped);
  ASSERT_EQ(a.passes.size(), b.passes.size());
  for (size_t p = 0; p < a.passes.size(); ++p) {
    SCOPED_TRACE(p);
    EXPECT_LE(a.passes[p].correspondences, o.max_correspondences);
    EXPECT_GT(a.passes[p].correspondences, o.max_correspondences / 2);
    EXPECT_EQ(a.passes[p].correspondences, b.passes[p].correspondences);
    EXPECT_EQ(a.passes[p].inliers, b.passes[p].inliers);
    EXPECT_EQ(a.passes[p].cam_from_map.translation, b.passes[p].cam_from_map.translation);
  }
  EXPECT_EQ(a.passes[2].edge_points, b.passes[2].edge_points);
  EXPECT_EQ(a.cam_from_map.translation, b.cam_from_map.translation);
  EXPECT_EQ(a.cam_from_map.rotation.coeffs(), b.cam_from_map.rotation.coeffs());
  EXPECT_EQ(a.covariance, b.covariance);
}

// Localizer::SetEdgeMap: the edge alignment takes its points from the edge layer, not from the
// projected map, and the passes are the same with or without it.
TEST_F(LocalizerRulesTest, AnEdgeLayerGivesTheEdgeAlignmentItsPoints) {
  const Rigid3d prior = Shift(0.2, 0.0, 0.3);
  LocalizerOptions o = Options();
  o.edge_alignment.enabled = true;
  o.min_inlier_ratio = 0.5;
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep()};
  PointMap uniform = *map_;  // the same points without a reflectance edge
  std::fill(uniform.intensity.begin(), uniform.intensity.end(), 0.5f);
  const LocalizationResult plain = RunOn(uniform, nullptr, o, script, prior);
  ASSERT_TRUE(plain.passes.back().edge_alignment_ran) << plain.reason;
  EXPECT_EQ(plain.passes.back().edge_points, 0);
  const LocalizationResult layered = RunOn(uniform, map_, o, script, prior);
  ASSERT_TRUE(layered.passes.back().edge_alignment_ran) << layered.reason;
  EXPECT_GT(layered.passes.back().edge_points, 0);
  EXPECT_LT(TranslationDistance(layered.passes.back().before_edge_alignment,
                                plain.passes.back().before_edge_alignment),
            kExact);
  const LocalizationResult hidden = RunOn(*map_, &uniform, o, script, prior);
  ASSERT_TRUE(hidden.passes.back().edge_alignment_ran) << hidden.reason;
  EXPECT_EQ(hidden.passes.back().edge_points, 0);
  log_ = std::make_shared<test::FakeNetworkLog>();
  Localizer loc(o, test::FakeNetworks(Camera(), script, log_, true), *map_, CamFromVelo());
  EXPECT_THROW(loc.SetEdgeMap(PointMap()), std::invalid_argument);
}

// localizer.hold_low_inlier_passes: a pass whose solve too few correspondences agree with keeps
// its start (or, with held_pass_takes_mlp, takes its MLP pose); off, the solve moves the estimate
// (and only the final status flags it).
TEST_F(LocalizerRulesTest, ALowInlierPassHoldsItsStartWhenAsked) {
  const Rigid3d prior = Shift(0.2, 0.0, 0.3);
  test::ScriptedStep noisy;
  noisy.outlier_fraction = 0.75;
  noisy.flow_correction = Shift(0.0, 0.0, -1.0);  // what its inliers say: 1 m forward
  LocalizerOptions o = Options();
  o.min_inlier_ratio = 0.5;
  test::ScriptedStep clean;
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), clean, noisy};
  const LocalizationResult moved = Run(o, script, prior);
  ASSERT_EQ(moved.passes.size(), 3u) << moved.reason;
  EXPECT_FALSE(moved.passes[2].held);
  EXPECT_GT(TranslationDistance(moved.cam_from_map, moved.passes[1].cam_from_map), 0.5);
  o.hold_low_inlier_passes = true;
  const LocalizationResult held = Run(o, script, prior);
  ASSERT_EQ(held.passes.size(), 3u) << held.reason;
  EXPECT_FALSE(held.passes[0].held);
  EXPECT_FALSE(held.passes[1].held);
  EXPECT_TRUE(held.passes[2].held);
  EXPECT_TRUE(held.passes[2].solver_used);
  EXPECT_LT(TranslationDistance(held.cam_from_map, held.passes[1].cam_from_map), kExact);
  EXPECT_EQ(held.status, LocalizationStatus::kLowInliers);
  EXPECT_NE(held.reason.find("kept its start"), std::string::npos) << held.reason;
  const double sr = o.prior_sigma_r_deg * M_PI / 180.0;  // the prior's spread, not the solve's
  EXPECT_NEAR(held.covariance(0, 0), sr * sr, 1e-15);
  // A clean last pass is not held.
  EXPECT_FALSE(Run(o, {ToTruth(prior), clean, clean}, prior).passes[2].held);
  // localizer.held_pass_takes_mlp: the held pass takes its MLP pose instead.
  o.held_pass_takes_mlp = true;
  test::ScriptedStep noisy_with_mlp = noisy;
  noisy_with_mlp.mlp_correction = Shift(0.3, 0.0, 0.0);
  const LocalizationResult took = Run(o, {ToTruth(prior), clean, noisy_with_mlp}, prior);
  ASSERT_EQ(took.passes.size(), 3u) << took.reason;
  EXPECT_TRUE(took.passes[2].held);
  EXPECT_LT(TranslationDistance(took.cam_from_map, took.passes[2].mlp_cam_from_map), kExact);
  EXPECT_NEAR(TranslationDistance(took.cam_from_map, took.passes[1].cam_from_map), 0.3, kExact);
  EXPECT_NE(took.reason.find("took its MLP pose"), std::string::npos) << took.reason;
}

// localizer.held_pass_mlp_share_t / _r: a held pass moves its camera centre and its orientation
// separately part of the way from its start to its MLP pose.
TEST_F(LocalizerRulesTest, AHeldPassMovesItsStartTowardsItsMlpPoseByTheShares) {
  const Rigid3d prior = Shift(0.2, 0.0, 0.3);
  test::ScriptedStep noisy;
  noisy.outlier_fraction = 0.75;
  noisy.flow_correction = Shift(0.0, 0.0, -1.0);
  noisy.mlp_correction = Shift(0.3, 0.0, 0.0) * Yaw(2.0);
  LocalizerOptions o = Options();
  o.min_inlier_ratio = 0.5;
  o.hold_low_inlier_passes = true;
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep(), noisy};
  auto centre = [](const Rigid3d& cam_from_map) { return cam_from_map.Inverse().translation; };
  constexpr double kAngle = 1e-9;  // rad: the same slerp

  o.held_pass_mlp_share_r = 0.5;  // half the orientation, none of the centre
  const LocalizationResult half = Run(o, script, prior);
  ASSERT_EQ(half.passes.size(), 3u) << half.reason;
  ASSERT_TRUE(half.passes[2].held);
  const Rigid3d& start = half.passes[1].cam_from_map;
  const Rigid3d& mlp = half.passes[2].mlp_cam_from_map;
  EXPECT_GT(RotationAngle(start, mlp), 1.9 * M_PI / 180.0);
  EXPECT_LT((centre(half.cam_from_map) - centre(start)).norm(), kExact);
  EXPECT_NEAR(RotationAngle(half.cam_from_map, start), 0.5 * RotationAngle(start, mlp), kAngle);
  EXPECT_NEAR(RotationAngle(half.cam_from_map, mlp), 0.5 * RotationAngle(start, mlp), kAngle);
  EXPECT_NE(half.reason.find("moved its start towards its MLP pose"), std::string::npos)
      << half.reason;

  o.held_pass_mlp_share_r = 0.0;  // all of the centre, none of the orientation
  o.held_pass_mlp_share_t = 1.0;
  const LocalizationResult centred = Run(o, script, prior);
  ASSERT_TRUE(centred.passes[2].held) << centred.reason;
  EXPECT_LT((centre(centred.cam_from_map) - centre(centred.passes[2].mlp_cam_from_map)).norm(),
            kExact);
  EXPECT_LT(RotationAngle(centred.cam_from_map, centred.passes[1].cam_from_map), kAngle);

  o.held_pass_mlp_share_r = 1.0;  // both whole: the MLP pose, as held_pass_takes_mlp gives it
  const LocalizationResult whole = Run(o, script, prior);
  EXPECT_LT(TranslationDistance(whole.cam_from_map, whole.passes[2].mlp_cam_from_map), kExact);
  EXPECT_LT(RotationAngle(whole.cam_from_map, whole.passes[2].mlp_cam_from_map), kAngle);

  o.held_pass_takes_mlp = true;  // the two ways are exclusive
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.held_pass_takes_mlp = false;
  o.held_pass_mlp_share_t = 1.5;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

// localizer.solve_forward_share: a pass that takes its solve moves the camera centre along its
// start's forward axis by that share of the solve's move, and across it and in orientation as the
// solve does.
TEST_F(LocalizerRulesTest, ASolvesMoveAlongTheForwardAxisIsScaledByTheShare) {
  const Rigid3d prior = Shift(0.4, -0.1, 0.6) * Yaw(2.0);
  // Pass 1's flow leads to the truth (the map frame's origin); later passes' flows say "stay".
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), ToTruth(Rigid3d())};
  auto centre = [](const Rigid3d& cam_from_map) { return cam_from_map.Inverse().translation; };
  auto forward = [](const Rigid3d& cam_from_map) {
    return Eigen::Vector3d(cam_from_map.rotation.inverse() * Eigen::Vector3d::UnitZ());
  };
  constexpr double kAngle = 0.2 * M_PI / 180.0;  // rad: the solve's orientation, as solved
  for (const double share : {1.0, 0.5, 0.0}) {
    SCOPED_TRACE(share);
    LocalizerOptions o = Options();
    o.passes = 1;
    o.solve_forward_share = share;
    const LocalizationResult r = Run(o, script, prior);
    ASSERT_EQ(r.passes.size(), 1u) << r.reason;
    ASSERT_TRUE(r.passes[0].solver_used) << r.reason;
    const Eigen::Vector3d f = forward(prior), c_start = centre(prior), c = centre(r.cam_from_map);
    // Along the start's forward axis: that share of the way to the truth (at 0).
    EXPECT_NEAR((c - c_start).dot(f), share * (-c_start.dot(f)), kSolved);
    // Across it, and in orientation, at the truth.
    EXPECT_LT((c - c.dot(f) * f).norm(), kSolved);
    EXPECT_LT(RotationAngle(r.cam_from_map, Rigid3d()), kAngle);
  }
  LocalizerOptions bad = Options();
  bad.solve_forward_share = 1.5;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// localizer.covariance_scale multiplies the solve's covariance; the prior's spread, reported where
// no solve is taken, stays as it is.
TEST_F(LocalizerRulesTest, TheSolvesCovarianceIsScaledByCovarianceScale) {
  const Rigid3d prior = Shift(0.4, -0.1, 0.6) * Yaw(2.0);
  const std::vector<test::ScriptedStep> script = {ToTruth(prior)};
  auto run = [&](double scale, LocalizerMode mode) {
    LocalizerOptions o = Options(mode);
    o.passes = 1;
    o.covariance_scale = scale;
    return Run(o, script, prior);
  };
  const LocalizationResult raw = run(1.0, LocalizerMode::kHybrid);
  const LocalizationResult scaled = run(20.0, LocalizerMode::kHybrid);
  ASSERT_TRUE(raw.success && scaled.success) << raw.reason << scaled.reason;
  EXPECT_LT((scaled.covariance - 20.0 * raw.covariance).norm(), 1e-12 * raw.covariance.norm());
  const LocalizationResult mlp = run(20.0, LocalizerMode::kMlp);
  const double st = Options().prior_sigma_t_m;
  EXPECT_NEAR(mlp.covariance(5, 5), st * st, 1e-15);
  LocalizerOptions bad = Options();
  bad.covariance_scale = 0.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// With solve_forward_share the reported covariance follows the estimate: along the start's forward
// axis it holds (1 - share) of the start's spread (prior_sigma_t_m) and share of the solve's;
// across that axis and in orientation it is the solve's.
TEST_F(LocalizerRulesTest, TheCovarianceFollowsTheForwardShare) {
  // The flow leads to a pose turned away from the start's orientation, so that the start's
  // forward axis differs from the solved camera's.
  const Rigid3d prior = Shift(0.4, -0.1, 0.6) * Yaw(12.0);
  test::ScriptedStep step;
  step.flow_correction = Shift(0.1, 0.0, 0.2) * Yaw(-8.0) * prior.Inverse();
  const std::vector<test::ScriptedStep> script = {step};
  auto run = [&](double share) {
    LocalizerOptions o = Options();
    o.passes = 1;
    o.solve_forward_share = share;
    return Run(o, script, prior);
  };
  const LocalizationResult whole = run(1.0);
  ASSERT_TRUE(whole.success) << whole.reason;
  const Matrix6d& c1 = whole.covariance;
  // The tangent's translation dt shifts the pose as [I | dt] * pose (docs/conventions.md): find
  // the dt that moves the camera centre along the start's forward axis, from three such shifts.
  const Rigid3d& x = whole.cam_from_map;
  ASSERT_GT(RotationAngle(x, prior), 15.0 * M_PI / 180.0);
  const Eigen::Vector3d f = prior.rotation.inverse() * Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d centre_of_dt;
  for (int i = 0; i < 3; ++i) {
    const Rigid3d shifted(x.rotation, x.translation + Eigen::Vector3d::Unit(i));
    centre_of_dt.col(i) = shifted.Inverse().translation - x.Inverse().translation;
  }
  const Eigen::Vector3d g = centre_of_dt.inverse() * f;  // unit: the shift is rigid
  const Eigen::Vector3d u = g.unitOrthogonal(), v = g.cross(u);
  const double sigma = Options().prior_sigma_t_m;
  constexpr double kTol = 1e-12;
  // The solve's own spread along that axis is far below the start's (a clean scripted flow).
  ASSERT_LT(g.dot(c1.block<3, 3>(3, 3) * g), 0.01 * sigma * sigma);
  for (const double share : {0.5, 0.0}) {
    SCOPED_TRACE(share);
    const LocalizationResult r = run(share);
    ASSERT_TRUE(r.success) << r.reason;
    ASSERT_LT(RotationAngle(r.cam_from_map, x), 1e-9);  // the same solve, its orientation kept
    const Matrix6d& c = r.covariance;
    const auto tt = [](const Matrix6d& m) { return Eigen::Matrix3d(m.block<3, 3>(3, 3)); };
    EXPECT_NEAR(g.dot(tt(c) * g),
                share * share * g.dot(tt(c1) * g) + (1 - share) * (1 - share) * sigma * sigma,
                kTol);
    EXPECT_NEAR(u.dot(tt(c) * u), u.dot(tt(c1) * u), kTol);
    EXPECT_NEAR(v.dot(tt(c) * v), v.dot(tt(c1) * v), kTol);
    EXPECT_NEAR(u.dot(tt(c) * v), v.dot(tt(c1) * u), kTol);
    EXPECT_NEAR(g.dot(tt(c) * u), share * g.dot(tt(c1) * u), kTol);
    EXPECT_LT((c.block<3, 3>(0, 0) - c1.block<3, 3>(0, 0)).norm(), kTol);
    // Rotation against the translation across the axis unchanged, along it scaled by the share.
    EXPECT_LT((c.block<3, 3>(0, 3) * u - c1.block<3, 3>(0, 3) * u).norm(), kTol);
    EXPECT_LT((c.block<3, 3>(0, 3) * g - share * c1.block<3, 3>(0, 3) * g).norm(), kTol);
  }
}

// localizer.held_pass_solve_share_across: a held pass also moves its camera centre by that share
// of its solve's move across the start's forward axis, and not along it.
TEST_F(LocalizerRulesTest, AHeldPassMovesAcrossByPartOfItsSolve) {
  const Rigid3d prior = Shift(0.2, 0.0, 0.3);
  // Pass 3's flow is mostly outliers (so it is held) and says: 0.4 m to the left, 1 m forward.
  test::ScriptedStep noisy;
  noisy.outlier_fraction = 0.75;
  noisy.flow_correction = Shift(0.4, 0.0, -1.0);
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep(), noisy};
  auto centre = [](const Rigid3d& cam_from_map) { return cam_from_map.Inverse().translation; };
  constexpr double kNoisySolve = 0.05;  // m: a solve of the mostly-outlier flow lands this near
  for (const double share : {0.0, 0.5, 1.0}) {
    SCOPED_TRACE(share);
    LocalizerOptions o = Options();
    o.min_inlier_ratio = 0.5;
    o.hold_low_inlier_passes = true;
    o.held_pass_solve_share_across = share;
    const LocalizationResult r = Run(o, script, prior);
    ASSERT_EQ(r.passes.size(), 3u) << r.reason;
    ASSERT_TRUE(r.passes[2].held) << r.reason;
    const Rigid3d& start = r.passes[1].cam_from_map;  // at the truth, the map frame's axes
    const Eigen::Vector3d move = centre(r.cam_from_map) - centre(start);
    // The solve's centre lies 0.4 m to the left (-x) and 1 m ahead (+z): across the forward axis
    // the pass takes that share of the 0.4 m, along it nothing, and it keeps its orientation.
    EXPECT_NEAR(move.x(), -0.4 * share, kNoisySolve);
    const Eigen::Vector3d forward = start.rotation.inverse() * Eigen::Vector3d::UnitZ();
    EXPECT_NEAR(move.dot(forward), 0.0, 1e-9);  // along the start's forward axis: nothing
    EXPECT_NEAR(move.y(), 0.0, kNoisySolve);
    EXPECT_LT(RotationAngle(r.cam_from_map, start), 1e-9);
    if (share > 0.0) {
      EXPECT_NE(r.reason.find("part of its solve's way across"), std::string::npos) << r.reason;
    }
  }
  LocalizerOptions bad = Options();
  bad.hold_low_inlier_passes = true;
  bad.held_pass_takes_mlp = true;  // a held pass takes its MLP pose: no share of the solve
  bad.held_pass_solve_share_across = 0.5;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad.held_pass_takes_mlp = false;
  bad.held_pass_solve_share_across = -0.1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// localizer.flag_max_distance_from_prior_m: a good solve that ends further from the prior than
// the bound is not flagged successful (its pose is kept); within it, or with the check off, it is.
TEST_F(LocalizerRulesTest, AnEstimateFarFromThePriorIsNotFlaggedWhenAsked) {
  const Rigid3d prior = Shift(0.4, 0.0, 0.3);  // 0.5 m from the truth, where the flow leads
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep()};
  LocalizerOptions o = Options();
  const LocalizationResult unchecked = Run(o, script, prior);
  ASSERT_TRUE(unchecked.success) << unchecked.reason;
  o.flag_max_distance_from_prior_m = 0.6;
  const LocalizationResult within = Run(o, script, prior);
  EXPECT_TRUE(within.success) << within.reason;
  o.flag_max_distance_from_prior_m = 0.4;
  const LocalizationResult far = Run(o, script, prior);
  EXPECT_FALSE(far.success);
  EXPECT_EQ(far.status, LocalizationStatus::kFarFromPrior);
  EXPECT_NE(far.reason.find("flag_max_distance_from_prior_m"), std::string::npos) << far.reason;
  EXPECT_LT(TranslationDistance(far.cam_from_map, unchecked.cam_from_map), kExact);
  o.flag_max_distance_from_prior_m = -1.0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

// ground: the final estimate (or, with after_every_pass, each pass's) is turned and lifted onto
// the street's road, 1.6 m below the true camera; its forward error stays; no road, no snap.
TEST_F(LocalizerRulesTest, TheGroundStepSetsHeightAndTiltFromTheRoadBelow) {
  const Rigid3d pitch(
      Eigen::Quaterniond(Eigen::AngleAxisd(1.0 * M_PI / 180.0, Eigen::Vector3d::UnitX())),
      Eigen::Vector3d::Zero());
  const Rigid3d prior = Shift(0.0, 0.12, 0.3) * pitch;  // 0.12 m low, 1 deg pitch, 0.3 m forward
  LocalizerOptions o = Options(LocalizerMode::kMlp);    // the network says "stay"
  o.ground.enabled = true;
  o.ground.camera_up = {0.0, -1.0, 0.0};
  o.ground.height_m = 1.6;
  o.ground.after_every_pass = false;
  const LocalizationResult r = Run(o, {test::ScriptedStep()}, prior);
  ASSERT_TRUE(r.success) << r.reason;
  ASSERT_EQ(r.passes.size(), 3u);
  EXPECT_FALSE(r.passes[0].ground_ran);
  EXPECT_TRUE(r.passes[2].ground_snapped);
  EXPECT_GE(r.passes[2].ground_inliers, o.ground.min_inliers);
  EXPECT_LT(TranslationDistance(r.passes[2].before_ground, prior), kExact);
  const Rigid3d map_from_cam = r.cam_from_map.Inverse();
  EXPECT_NEAR(map_from_cam.translation.y(), 0.0, 0.005);  // the truth's height
  EXPECT_NEAR(map_from_cam.translation.z(), prior.Inverse().translation.z(), 0.01);
  EXPECT_LT(r.cam_from_map.rotation.angularDistance(Eigen::Quaterniond::Identity()) * 180 / M_PI,
            0.05);
  // The covariance: the prior's, with the height's variance cut to about sigma_height_m^2.
  EXPECT_LT(r.covariance(4, 4), 2.0 * o.ground.sigma_height_m * o.ground.sigma_height_m);
  EXPECT_NEAR(r.covariance(5, 5), o.prior_sigma_t_m * o.prior_sigma_t_m, 1e-9);
  // after_every_pass: every pass snaps, to the same place.
  o.ground.after_every_pass = true;
  const LocalizationResult every = Run(o, {test::ScriptedStep()}, prior);
  ASSERT_TRUE(every.success) << every.reason;
  for (const PassResult& p : every.passes) EXPECT_TRUE(p.ground_snapped);
  EXPECT_LT(TranslationDistance(every.cam_from_map, r.cam_from_map), 0.005);
  // No road in the window (a rig 5 m above its road): the estimate is kept.
  o.ground.height_m = 5.0;
  const LocalizationResult none = Run(o, {test::ScriptedStep()}, prior);
  EXPECT_TRUE(none.passes[2].ground_ran);
  EXPECT_FALSE(none.passes[2].ground_snapped);
  EXPECT_LT(TranslationDistance(none.cam_from_map, prior), kExact);
}

// ground.tilt_tolerance_deg: an estimate from a solve keeps a tilt to the road within the tolerance
// of the rig's and is turned onto its edge beyond it; the network's direct pose (mode mlp: no
// solve) is turned onto the rig's tilt whole. The rig's camera_up here lies 1 deg from the
// street's true normal, so the step turns an estimate near the truth by about 1 deg when whole,
// by the tolerance less from a solve.
TEST_F(LocalizerRulesTest, TheTiltToleranceKeepsASolvesTiltButNotTheNetworksPose) {
  constexpr double kRigOffDeg = 1.0, kToleranceDeg = 0.2;
  constexpr double kNearTruthDeg = 0.3;  // the solve's (~0.15 deg here) and the plane's tilt errors
  constexpr double kSamePlaneDeg = 1e-6;  // two snaps of one estimate on one plane
  const Eigen::Vector3d up =
      Eigen::AngleAxisd(kRigOffDeg * M_PI / 180.0, Eigen::Vector3d::UnitX()) *
      Eigen::Vector3d(0.0, -1.0, 0.0);
  auto ground_turn_deg = [](const LocalizationResult& r) {
    return r.cam_from_map.rotation.angularDistance(r.passes.back().before_ground.rotation) * 180 /
           M_PI;
  };
  LocalizerOptions o = Options();
  o.ground.enabled = true;
  o.ground.camera_up = {up.x(), up.y(), up.z()};
  o.ground.height_m = 1.6;
  o.ground.tilt_tolerance_deg = kToleranceDeg;
  const Rigid3d prior = Shift(0.4, 0.0, 0.3);
  const std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep()};
  const LocalizationResult kept = Run(o, script, prior);
  ASSERT_TRUE(kept.success) << kept.reason;
  ASSERT_TRUE(kept.passes.back().ground_snapped);
  ASSERT_TRUE(kept.passes.back().solver_used && !kept.passes.back().held);
  o.ground.tilt_tolerance_deg = 0.0;
  const LocalizationResult whole = Run(o, script, prior);
  ASSERT_LT(
      TranslationDistance(whole.passes.back().before_ground, kept.passes.back().before_ground),
      kExact);
  EXPECT_NEAR(ground_turn_deg(whole), kRigOffDeg, kNearTruthDeg);
  EXPECT_NEAR(ground_turn_deg(whole) - ground_turn_deg(kept), kToleranceDeg, kSamePlaneDeg);
  // Mode mlp at the truth, the network saying "stay": no solve, so the tilt is turned whole
  // whatever the tolerance.
  o.mode = LocalizerMode::kMlp;
  const LocalizationResult mlp_whole = Run(o, {test::ScriptedStep()}, Rigid3d());
  o.ground.tilt_tolerance_deg = kToleranceDeg;
  const LocalizationResult mlp = Run(o, {test::ScriptedStep()}, Rigid3d());
  ASSERT_TRUE(mlp.passes.back().ground_snapped);
  EXPECT_NEAR(ground_turn_deg(mlp), kRigOffDeg, kNearTruthDeg);
  EXPECT_NEAR(ground_turn_deg(mlp), ground_turn_deg(mlp_whole), kSamePlaneDeg);
}

// forward_search.before_pass 3: before pass 3 the network's flow is queried from each start of the
// scan (17 from -2 to 2 m), and pass 3 starts from the one whose flow is shortest (the camera
// advanced by its offset); a flow that says "stay" everywhere keeps the estimate; MLP mode skips
// it.
TEST_F(LocalizerRulesTest, TheForwardSearchStartsItsPassWhereTheFlowIsShortest) {
  const Rigid3d prior = Shift(0.3, 0.0, 0.4);
  LocalizerOptions o = Options();
  o.forward_search.before_pass = 3;
  constexpr int kStarts = 17, kBest = 12;  // offset (12 - 8) x 0.25 = 1.0 m
  constexpr double kBestOffset = 1.0;
  // Calls: pass 1 (to the truth), pass 2 (stay), the scan's 17; pass 3 takes the scan's output
  // at its pick (there the flow says stay) instead of running the network again.
  std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep()};
  for (int k = 0; k < kStarts; ++k) {
    test::ScriptedStep scan;
    scan.flow_correction = Shift(0.0, 0.0, 0.3 * (k - kBest));  // longer flows away from kBest
    script.push_back(scan);
  }
  test::ScriptedStep never;  // a 20th call would take the estimate 5 m away
  never.flow_correction = never.mlp_correction = Shift(5.0, 0.0, 0.0);
  script.push_back(never);
  const LocalizationResult r = Run(o, script, prior);
  ASSERT_EQ(r.passes.size(), 3u) << r.reason;
  ASSERT_EQ(log_->calls.size(), 2u + kStarts);
  for (int k = 0; k < kStarts; ++k) EXPECT_TRUE(log_->calls[2 + k].query.flow);
  EXPECT_FALSE(r.passes[1].forward_searched);
  EXPECT_TRUE(r.passes[2].forward_searched);
  EXPECT_NEAR(r.passes[2].forward_shift_m, kBestOffset, kExact);
  // The camera advanced 1 m along its forward axis from pass 2's estimate (the truth).
  ASSERT_LT(TranslationDistance(r.passes[1].cam_from_map, Rigid3d()), kSolved);
  EXPECT_LT(TranslationDistance(r.cam_from_map, Shift(0.0, 0.0, -kBestOffset)), kSolved);
  EXPECT_GT(r.passes[2].times.network_s, 0.0);

  // A flow that says "stay" from every start: the estimate stays.
  const LocalizationResult still = Run(o, {ToTruth(prior), test::ScriptedStep()}, prior);
  ASSERT_EQ(still.passes.size(), 3u) << still.reason;
  EXPECT_EQ(still.passes[2].forward_shift_m, 0.0);
  EXPECT_LT(TranslationDistance(still.cam_from_map, Rigid3d()), kSolved);
  // MLP mode: no scan.
  o.mode = LocalizerMode::kMlp;
  const LocalizationResult mlp = Run(o, script, prior);
  EXPECT_EQ(log_->calls.size(), 3u);
  EXPECT_FALSE(mlp.passes[2].forward_searched);
  // A pass beyond localizer.passes is an error.
  o.forward_search.before_pass = 4;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

// forward_search.unflag_at_range_end: a scan whose shortest flow lies at its last offset (+2 m)
// keeps that pick, but the success flag is false (status kForwardSearchAtEnd) with a reason that
// names the pass; off, the same run gives the same estimate and is flagged successful. A pick
// inside the range is flagged.
TEST_F(LocalizerRulesTest, AForwardSearchPickAtTheEndOfItsRangeIsNotFlagged) {
  const Rigid3d prior = Shift(0.3, 0.0, 0.4);
  LocalizerOptions o = Options();
  o.forward_search.before_pass = 3;
  constexpr int kStarts = 17;
  auto script_with_best = [&](int best) {
    std::vector<test::ScriptedStep> script = {ToTruth(prior), test::ScriptedStep()};
    for (int k = 0; k < kStarts; ++k) {
      test::ScriptedStep scan;
      scan.flow_correction = Shift(0.0, 0.0, 0.3 * (k - best));  // longer flows away from best
      script.push_back(scan);
    }
    return script;
  };
  const LocalizationResult end = Run(o, script_with_best(kStarts - 1), prior);
  ASSERT_EQ(end.passes.size(), 3u) << end.reason;
  EXPECT_NEAR(end.passes[2].forward_shift_m, 2.0, kExact);
  EXPECT_TRUE(end.passes[2].forward_at_end);
  EXPECT_FALSE(end.success);
  EXPECT_EQ(end.status, LocalizationStatus::kForwardSearchAtEnd);
  EXPECT_NE(end.reason.find("before pass 3"), std::string::npos) << end.reason;
  EXPECT_NE(end.reason.find("forward_search.unflag_at_range_end"), std::string::npos) << end.reason;
  EXPECT_TRUE(end.covariance.allFinite());

  const LocalizationResult inside = Run(o, script_with_best(13), prior);  // 1.25 m
  EXPECT_NEAR(inside.passes[2].forward_shift_m, 1.25, kExact);
  EXPECT_FALSE(inside.passes[2].forward_at_end);
  EXPECT_TRUE(inside.success) << inside.reason;

  o.forward_search.unflag_at_range_end = false;
  const LocalizationResult off = Run(o, script_with_best(kStarts - 1), prior);
  EXPECT_TRUE(off.passes[2].forward_at_end);
  EXPECT_TRUE(off.success) << off.reason;
  EXPECT_EQ(off.status, LocalizationStatus::kOk);
  EXPECT_EQ(TranslationDistance(off.cam_from_map, end.cam_from_map), 0.0);  // only the flag differs
  EXPECT_EQ(off.covariance, end.covariance);
}

TEST_F(LocalizerRulesTest, BadInputsGiveErrorsOrReasons) {
  test::ScriptedStep stay;
  cv::Mat small;
  cv::resize(Image(), small, cv::Size(100, 50));
  log_ = std::make_shared<test::FakeNetworkLog>();
  Localizer loc(Options(), test::FakeNetworks(Camera(), {stay}, log_), *map_, CamFromVelo());
  EXPECT_THROW(loc.Localize(small, Camera(), Rigid3d()), std::invalid_argument);
  const LocalizationResult far = loc.Localize(Image(), Camera(), Shift(0, 5000, 0));
  EXPECT_EQ(far.status, LocalizationStatus::kNoMap);
  EXPECT_NE(far.reason.find("no map near this pose"), std::string::npos) << far.reason;
  EXPECT_TRUE(log_->calls.empty());  // the network never ran
  Rigid3d nan;
  nan.translation.x() = std::nan("");
  const LocalizationResult bad = loc.Localize(Image(), Camera(), nan);
  EXPECT_EQ(bad.status, LocalizationStatus::kBadPrior);
  EXPECT_FALSE(bad.success);
  EXPECT_TRUE(bad.passes.empty());
}

TEST_F(LocalizerRulesTest, OneNetworkPerDistinctCheckpointServesItsPasses) {
  LocalizerOptions o = Options();
  o.models = {"a.ckpt", "b.ckpt", "a.ckpt"};
  log_ = std::make_shared<test::FakeNetworkLog>();
  Localizer loc(o, test::FakeNetworks(Camera(), {test::ScriptedStep()}, log_), *map_,
                CamFromVelo());
  EXPECT_EQ(loc.network_count(), 2u);
  EXPECT_EQ(log_->loaded, (std::vector<std::string>{"a.ckpt", "b.ckpt"}));
  const LocalizationResult r = loc.Localize(Image(), Camera(), Rigid3d());
  ASSERT_EQ(r.passes.size(), 3u) << r.reason;
  EXPECT_EQ(log_->call_network, (std::vector<int>{0, 1, 0}));
  EXPECT_EQ(log_->images.size(), 2u);  // each network gets the frame's image once
  o.models = {"a.ckpt", "b.ckpt"};     // neither one nor one per pass
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

// The grey-image ablation reaches the network: its image input is uniform, the camera's is not
// (a check of the input itself, which holds on any BLAS).
TEST(LocalizeFramesTest, GreyImagesReachTheNetworkAsAUniformInput) {
  test::TempDir dir;
  test::KittiFixtureOptions f;
  f.num_frames = 2;
  f.width = 96;
  f.height = 32;
  test::WriteKittiFixture(dir.path(), f);
  for (const char* name : {"000000.png", "000001.png"}) {  // textured camera images
    cv::Mat image;
    cv::resize(Image(), image, cv::Size(f.width, f.height));
    cv::imwrite(dir / ("sequences/00/image_2/" + std::string(name)), image);
  }
  const KittiSequence sequence(dir.path(), "00");
  auto log = std::make_shared<test::FakeNetworkLog>();
  LocalizerOptions o = Options(LocalizerMode::kMlp);
  o.coarse_passes = 0;
  Localizer loc(o, test::FakeNetworks(sequence.camera2(), {test::ScriptedStep()}, log), StreetMap(),
                sequence.calibration().Cam2FromVelo());
  const std::vector<FramePerturbation> perturbations = SamplePerturbations({0, 1}, 5, 1.0, 2.0);
  LocalizeFrames(loc, sequence, perturbations, "", false);
  LocalizeFrames(loc, sequence, perturbations, "", false, /*grey_images=*/true);
  ASSERT_EQ(log->images.size(), 4u);
  auto spread = [](const cv::Mat& image) {
    double lo = 0, hi = 0;
    cv::minMaxLoc(image.reshape(1), &lo, &hi);
    return hi - lo;
  };
  constexpr double kUniform = 1e-6;  // the normalised input's spread over a uniform image
  for (int k = 0; k < 2; ++k) {
    EXPECT_GT(spread(log->images[k]), 0.1) << "camera frame " << k;
    // Per channel: one value everywhere.
    std::vector<cv::Mat> channels;
    cv::split(log->images[2 + k], channels);
    for (const cv::Mat& c : channels) EXPECT_LT(spread(c), kUniform) << "grey frame " << k;
  }
}

}  // namespace
}  // namespace lhmap::pipeline
