// Edge alignment (solver/edge_align.h) on a seeded synthetic scene: a striped road and a wall of
// painted panels, seen by a pinhole camera. The image is ray-cast from the same geometry, so its
// edges lie where the map's reflectance changes. Checks: the one-block cost equals per-point
// EdgeDistanceError blocks under the same loss, its gradient matches numeric differentiation, the
// edge points are the visible reflectance edges, the occluding contours lie on a panel's outline
// at its depth, the alignment recovers the pose from a start off by the localizer's typical
// last-pass error, the gate keeps the start where the image's edges single out no pose, and every
// guard keeps the start.
#include "lhmap/solver/edge_align.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <random>
#include <tuple>

#include "lhmap/core/parallel.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/refine.h"
#include "lhmap/solver/synthetic.h"
#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kRelTol = 1e-8;          // one-block vs per-point cost and gradient
constexpr double kGradientRelTol = 1e-4;  // analytic vs central-difference gradient
// After alignment from kStartT / kStartR: the edges are found to the pixel (Canny) and the edge
// points lie on the paint's borders, so the alignment is good to well under a pixel's worth of
// pose: 250 px focal length, edges 5-25 m away (measured: 0.03-0.05 m, 0.01-0.05 deg).
constexpr double kRecoveredT = 0.07;  // m
constexpr double kRecoveredR = 0.1;   // deg
constexpr double kGain = 0.6;         // and, summed over the starts, at most this share
constexpr double kStartT = 0.15;      // m per axis
// Edge points at the truth: the midpoints of pairs across a paint border lie on it, to the
// Canny edge's pixel (the scene's points are 0.1 m apart: 1-6 px at this camera).
constexpr float kMedianEdgeDistancePx = 1.0f;
constexpr float kP90EdgeDistancePx = 2.0f;
constexpr double kStartR = 0.4;  // deg per axis
// The gate (EdgeAlignOptions::min_improvement): from kStartT / kStartR the solve lowers the mean
// edge distance by far more than this share (measured: 0.5-0.7), at the truth by far less
// (0.0-0.02).
constexpr double kGate = 0.1;
// Occluding contours of a panel 10 m ahead of a wall: a point between the panel's last pixel
// and the wall's first, to half a pixel, and at the panel's depth.
constexpr double kContourPx = 1.0;
constexpr double kContourDepthM = 0.05;
// The truncated edge distance against OpenCV's exact transform: both are square roots of the
// same integer squared distances, so equal to float rounding.
constexpr double kFieldTolPx = 1e-5;

// The scene of solver/synthetic.h at a small camera (fast tests).
SyntheticEdgeScene MakeScene() {
  return MakeSyntheticEdgeScene(PinholeCamera(250.0, 250.0, 200.0, 60.0, 400, 150), 5);
}

EdgeAlignOptions TestOptions() {
  EdgeAlignOptions o;
  o.max_points = 3000;
  return o;
}

Rigid3d Perturbed(const Rigid3d& truth, double t_m, double r_deg, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  Vector6d delta;
  for (int k = 0; k < 3; ++k) delta[k] = unit(rng) * r_deg * M_PI / 180.0;
  for (int k = 3; k < 6; ++k) delta[k] = unit(rng) * t_m;
  PoseBlock in = ToPoseBlock(truth), out;
  PoseManifold().Plus(in.data(), delta.data(), out.data());
  return FromPoseBlock(out.data());
}

struct Field {
  cv::Mat blurred;
  std::unique_ptr<EdgeDistanceError::Grid> grid;
  std::unique_ptr<EdgeDistanceError::Interpolator> interpolator;
};

Field MakeField(const SyntheticEdgeScene& s, double blur) {
  Field f;
  cv::GaussianBlur(EdgeDistanceField(TestOptions(), s.grey), f.blurred, cv::Size(0, 0), blur);
  f.grid = std::make_unique<EdgeDistanceError::Grid>(f.blurred.ptr<float>(), 0, f.blurred.rows, 0,
                                                     f.blurred.cols);
  f.interpolator = std::make_unique<EdgeDistanceError::Interpolator>(*f.grid);
  return f;
}

double Cost(ceres::Problem* problem, std::vector<double>* gradient) {
  double cost = 0.0;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, gradient, nullptr);
  return cost;
}

TEST(EdgeNormalCost, MatchesPerPointBlocksAndNumericGradient) {
  const SyntheticEdgeScene s = MakeScene();
  const Field f = MakeField(s, 1.0);
  const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, 1);
  const std::vector<Eigen::Vector3d> points =
      SelectEdgePoints(TestOptions(), s.camera, s.points, s.intensity, start);
  ASSERT_GT(points.size(), 500u);
  constexpr double kSigma = 7.0;
  ceres::CauchyLoss loss(2.0 / kSigma);

  PoseBlock one = ToPoseBlock(start), many = one;
  ceres::Problem::Options keep_loss;
  keep_loss.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem a(keep_loss), b(keep_loss);
  a.AddResidualBlock(new EdgeNormalCost(f.interpolator.get(), s.camera, kSigma, points, &loss),
                     nullptr, one.data());
  a.SetManifold(one.data(), NewPoseManifold());
  for (const Eigen::Vector3d& p : points) {
    b.AddResidualBlock(EdgeDistanceError::Create(f.interpolator.get(), p, s.camera, kSigma), &loss,
                       many.data());
  }
  b.SetManifold(many.data(), NewPoseManifold());
  std::vector<double> ga, gb;
  const double ca = Cost(&a, &ga), cb = Cost(&b, &gb);
  EXPECT_NEAR(ca, cb, kRelTol * cb);
  double gmax = 0.0;
  for (double g : gb) gmax = std::max(gmax, std::abs(g));
  ASSERT_EQ(ga.size(), 6u);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(ga[k], gb[k], kRelTol * gmax) << k;
  // The one block sums its points in blocks on OpenMP's threads: one thread and several give the
  // same cost and gradient (ASSERT_GT above: several blocks of its 256 points).
  {
    const int threads_before = ParallelThreads();
    SetParallelThreads(1);
    std::vector<double> g1;
    const double c1 = Cost(&a, &g1);
    SetParallelThreads(3);
    std::vector<double> g3;
    const double c3 = Cost(&a, &g3);
    SetParallelThreads(threads_before);
    EXPECT_EQ(c1, c3);
    EXPECT_EQ(g1, g3);
  }

  // Central differences of the cost along each tangent direction.
  constexpr double kStep = 1e-6;
  const PoseManifold manifold;
  for (int k = 0; k < 6; ++k) {
    double dp[6] = {0, 0, 0, 0, 0, 0}, dm[6] = {0, 0, 0, 0, 0, 0};
    dp[k] = kStep;
    dm[k] = -kStep;
    const PoseBlock x = ToPoseBlock(start);
    manifold.Plus(x.data(), dp, one.data());
    const double up = Cost(&a, nullptr);
    manifold.Plus(x.data(), dm, one.data());
    const double down = Cost(&a, nullptr);
    EXPECT_NEAR((up - down) / (2 * kStep), ga[k], kGradientRelTol * gmax) << k;
  }
}

TEST(SelectEdgePoints, KeepsVisibleReflectanceEdgesOnly) {
  const SyntheticEdgeScene s = MakeScene();
  const std::vector<Eigen::Vector3d> edge_points =
      SelectEdgePoints(TestOptions(), s.camera, s.points, s.intensity, s.gt_cam_from_map);
  ASSERT_GT(edge_points.size(), 500u);
  const cv::Mat field = EdgeDistanceField(TestOptions(), s.grey);
  double wall_z = 0.0;  // the farthest point in sight; the hidden ones lie 5 m behind
  for (size_t i = 0; i < s.hidden_begin; ++i) {
    wall_z = std::max(wall_z, (s.gt_cam_from_map * s.points[i].cast<double>()).z());
  }
  std::vector<float> distance;
  for (const Eigen::Vector3d& x : edge_points) {
    const Eigen::Vector3d p = s.gt_cam_from_map * x;
    ASSERT_LT(p.z(), wall_z + 0.5) << "a point behind the wall was paired";
    const int u = static_cast<int>(std::lround(s.camera.fx * p.x() / p.z() + s.camera.cx));
    const int v = static_cast<int>(std::lround(s.camera.fy * p.y() / p.z() + s.camera.cy));
    distance.push_back(field.at<float>(v, u));
  }
  std::sort(distance.begin(), distance.end());
  EXPECT_LE(distance[distance.size() / 2], kMedianEdgeDistancePx);
  EXPECT_LE(distance[distance.size() * 9 / 10], kP90EdgeDistancePx);
  // Uniform intensity has no edges.
  const std::vector<float> flat(s.points.size(), 0.3f);
  EXPECT_TRUE(SelectEdgePoints(TestOptions(), s.camera, s.points, flat, s.gt_cam_from_map).empty());
}

// A panel (x in [-2, 2] m, y in [-3, 0] m) 10 m ahead of a wall 25 m away, both of one
// intensity, seen from the origin; points every 0.05 m on the panel and 0.1 m on the wall.
struct PanelScene {
  PinholeCamera camera = PinholeCamera(250.0, 250.0, 200.0, 75.0, 400, 150);
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;
};

PanelScene MakePanelScene() {
  PanelScene s;
  for (double x = -2.0; x <= 2.0 + 1e-9; x += 0.05) {
    for (double y = -3.0; y <= 1e-9; y += 0.05) s.points.emplace_back(x, y, 10.0);
  }
  for (double x = -15.0; x <= 15.0; x += 0.1) {
    for (double y = -6.0; y <= 3.0; y += 0.1) {
      if (std::abs(x) > 2.05 || y < -3.05 || y > 0.05) s.points.emplace_back(x, y, 25.0);
    }
  }
  s.intensity.assign(s.points.size(), 0.3f);
  return s;
}

// The selection's partner search and the distance field run in blocks on OpenMP's threads
// (core/parallel.h): one thread and several give the same edge points in the same order, and the
// same field.
TEST(SelectEdgePoints, IsTheSameOnOneThreadAndOnSeveral) {
  const SyntheticEdgeScene s =
      MakeSyntheticEdgeScene(PinholeCamera(718.856, 718.856, 607.1928, 185.2157, 1241, 376), 1);
  EdgeAlignOptions o = TestOptions();
  o.depth_edges = true;
  const int threads_before = ParallelThreads();
  std::vector<Eigen::Vector3d> points[2];
  cv::Mat field[2];
  for (const int run : {0, 1}) {
    SetParallelThreads(run == 0 ? 1 : 3);
    points[run] = SelectEdgePoints(o, s.camera, s.points, s.intensity, s.gt_cam_from_map);
    field[run] = EdgeDistanceField(o, s.grey);
  }
  SetParallelThreads(threads_before);
  ASSERT_GT(points[0].size(), 4096u);  // several blocks of the search's 2048 points
  EXPECT_EQ(points[0], points[1]);
  EXPECT_EQ(cv::norm(field[0], field[1], cv::NORM_INF), 0.0);
}

// The edge points are found and thinned in the image's row-major order (SortByPixel), so the map's
// point order (which differs between LHMap file versions) does not change them.
TEST(SelectEdgePoints, DoNotDependOnThePointsOrder) {
  const SyntheticEdgeScene s =
      MakeSyntheticEdgeScene(PinholeCamera(718.856, 718.856, 607.1928, 185.2157, 1241, 376), 1);
  EdgeAlignOptions o = TestOptions();
  o.depth_edges = true;
  const std::vector<size_t> order = test::ShuffledOrder(s.points.size(), 13);
  const std::vector<Eigen::Vector3f> points = test::Permuted(s.points, order);
  const std::vector<float> intensity = test::Permuted(s.intensity, order);
  std::vector<Eigen::Vector3d> selected[2] = {
      SelectEdgePoints(o, s.camera, s.points, s.intensity, s.gt_cam_from_map),
      SelectEdgePoints(o, s.camera, points, intensity, s.gt_cam_from_map)};
  ASSERT_GT(selected[0].size(),
            static_cast<size_t>(2 * o.max_points));  // so that the thinning below keeps a part
  EXPECT_EQ(selected[0], selected[1]);
  for (std::vector<Eigen::Vector3d>& v : selected) ThinOutEvenly(o.max_points, &v);
  EXPECT_EQ(selected[0], selected[1]);
}

// A map that holds some points twice, with different intensities (e.g. two scans' returns merged
// without a voxel filter): the nearer-first sort breaks the tie by intensity, so which copy lights
// a pixel does not depend on which comes first either.
TEST(SelectEdgePoints, DuplicatedPointsDoNotDependOnTheirOrder) {
  const SyntheticEdgeScene s =
      MakeSyntheticEdgeScene(PinholeCamera(718.856, 718.856, 607.1928, 185.2157, 1241, 376), 1);
  const EdgeAlignOptions o = TestOptions();
  std::vector<Eigen::Vector3f> points = s.points;
  std::vector<float> intensity = s.intensity;
  for (size_t k = 0; k < s.points.size(); k += 2) {  // every other point again, its edge reversed
    points.push_back(s.points[k]);
    intensity.push_back(1.0f - s.intensity[k]);
  }
  const std::vector<size_t> order = test::ShuffledOrder(points.size(), 15);
  const std::vector<Eigen::Vector3d> selected[2] = {
      SelectEdgePoints(o, s.camera, points, intensity, s.gt_cam_from_map),
      SelectEdgePoints(o, s.camera, test::Permuted(points, order), test::Permuted(intensity, order),
                       s.gt_cam_from_map)};
  ASSERT_FALSE(selected[0].empty());
  EXPECT_EQ(selected[0], selected[1]);
}

TEST(SelectEdgePoints, FindsOccludingContoursOnTheNearSide) {
  const PanelScene s = MakePanelScene();
  EdgeAlignOptions o = TestOptions();
  EXPECT_TRUE(SelectEdgePoints(o, s.camera, s.points, s.intensity, Rigid3d()).empty())
      << "one intensity: no reflectance edges";
  o.depth_edges = true;
  const std::vector<Eigen::Vector3d> contour =
      SelectEdgePoints(o, s.camera, s.points, s.intensity, Rigid3d());
  // The panel's outline in the image: u in [150, 250], v in [0, 75] (its top edge at v = 0 is
  // the image's border: no wall above it in sight).
  const double u0 = s.camera.cx - 2.0 / 10.0 * s.camera.fx, u1 = s.camera.cx + 0.2 * s.camera.fx;
  const double v1 = s.camera.cy;
  int left = 0, right = 0, bottom = 0;
  for (const Eigen::Vector3d& x : contour) {
    EXPECT_NEAR(x.z(), 10.0, kContourDepthM);
    const Eigen::Vector2d uv = s.camera.Project(x);
    const double to_outline =
        std::min({std::abs(uv.x() - u0), std::abs(uv.x() - u1), std::abs(uv.y() - v1)});
    EXPECT_LE(to_outline, kContourPx) << uv.transpose();
    left += std::abs(uv.x() - u0) <= kContourPx;
    right += std::abs(uv.x() - u1) <= kContourPx;
    bottom += std::abs(uv.y() - v1) <= kContourPx;
  }
  // Every other row of the two sides (75 rows), every other column of the bottom (100 columns).
  EXPECT_GE(left, 30);
  EXPECT_GE(right, 30);
  EXPECT_GE(bottom, 40);
  o.contour_stride_px = 4;
  EXPECT_LT(SelectEdgePoints(o, s.camera, s.points, s.intensity, Rigid3d()).size(),
            contour.size() * 6 / 10);
  // A step smaller than the panel's 15 m: a contour; larger: none.
  o.depth_step = 2.0;  // 2 x 10 m + 0.5 m > 15 m
  EXPECT_TRUE(SelectEdgePoints(o, s.camera, s.points, s.intensity, Rigid3d()).empty());
}

TEST(AlignToImageEdges, RecoversThePoseFromTheLastPassesTypicalError) {
  const SyntheticEdgeScene s = MakeScene();
  PoseError sum_before, sum_after;
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, seed);
    Rigid3d x = start;
    const EdgeAlignSummary summary =
        AlignToImageEdges(TestOptions(), s.camera, s.grey, s.points, s.intensity, &x);
    ASSERT_TRUE(summary.aligned) << summary.reason;
    const PoseError before = ComputePoseError(start, s.gt_cam_from_map);
    const PoseError after = ComputePoseError(x, s.gt_cam_from_map);
    EXPECT_LT(after.translation_m, kRecoveredT)
        << "seed " << seed << " from " << before.translation_m;
    EXPECT_LT(after.rotation_deg, kRecoveredR)
        << "seed " << seed << " from " << before.rotation_deg;
    sum_before.translation_m += before.translation_m;
    sum_before.rotation_deg += before.rotation_deg;
    sum_after.translation_m += after.translation_m;
    sum_after.rotation_deg += after.rotation_deg;
    EXPECT_LT(summary.final_mean_distance_px, summary.start_mean_distance_px);
    EXPECT_GT(summary.num_points, 0);
    EXPECT_NEAR(summary.step_m, ComputePoseError(x, start).translation_m, 1e-9);
  }
  EXPECT_LT(sum_after.translation_m, kGain * sum_before.translation_m);
  EXPECT_LT(sum_after.rotation_deg, kGain * sum_before.rotation_deg);
}

TEST(AlignToImageEdges, GateKeepsTheStartWhereTheEdgesSingleOutNoPose) {
  const SyntheticEdgeScene s = MakeScene();
  EdgeAlignOptions o = TestOptions();
  o.min_contrast = kGate;
  for (uint64_t seed = 1; seed <= 3; ++seed) {  // the scene's own image: aligned
    const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, seed);
    Rigid3d x = start;
    const EdgeAlignSummary summary =
        AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &x);
    ASSERT_TRUE(summary.aligned) << "seed " << seed << ": " << summary.reason;
    EXPECT_GT(summary.contrast, kGate);
    EXPECT_LT(ComputePoseError(x, s.gt_cam_from_map).translation_m, kRecoveredT);
  }
  // An image whose edges have nothing to do with the map (another scene's, turned upside down):
  // the solve still finds a minimum, but no pose stands out, so the start is kept.
  cv::Mat unrelated;
  cv::flip(MakeSyntheticEdgeScene(s.camera, 9).grey, unrelated, -1);
  const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, 1);
  Rigid3d x = start;
  const EdgeAlignSummary summary =
      AlignToImageEdges(o, s.camera, unrelated, s.points, s.intensity, &x);
  EXPECT_FALSE(summary.aligned);
  EXPECT_LT(summary.contrast, kGate);
  EXPECT_NE(summary.reason.find("min_contrast"), std::string::npos) << summary.reason;
  EXPECT_EQ(ToPoseBlock(x), ToPoseBlock(start));
}

TEST(AlignToImageEdges, GuardsKeepTheStart) {
  const SyntheticEdgeScene s = MakeScene();
  const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, 2);
  {  // too few edge points
    EdgeAlignOptions o = TestOptions();
    o.min_points = 1000000;
    o.max_points = 0;
    Rigid3d x = start;
    const EdgeAlignSummary summary =
        AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &x);
    EXPECT_FALSE(summary.aligned);
    EXPECT_NE(summary.reason.find("edge points"), std::string::npos) << summary.reason;
    EXPECT_EQ(ToPoseBlock(x), ToPoseBlock(start));
  }
  {  // a step beyond max_step_m
    EdgeAlignOptions o = TestOptions();
    o.max_step_m = 1e-4;
    Rigid3d x = start;
    const EdgeAlignSummary summary =
        AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &x);
    EXPECT_FALSE(summary.aligned);
    EXPECT_NE(summary.reason.find("moved"), std::string::npos) << summary.reason;
    EXPECT_EQ(ToPoseBlock(x), ToPoseBlock(start));
  }
  {  // bad input
    Rigid3d x = start;
    cv::Mat colour;
    cv::cvtColor(s.grey, colour, cv::COLOR_GRAY2BGR);
    EXPECT_THROW(AlignToImageEdges(TestOptions(), s.camera, colour, s.points, s.intensity, &x),
                 std::invalid_argument);
    Rigid3d not_finite = start;
    not_finite.translation.x() = std::nan("");
    EXPECT_FALSE(
        AlignToImageEdges(TestOptions(), s.camera, s.grey, s.points, s.intensity, &not_finite)
            .aligned);
    EdgeAlignOptions neither = TestOptions();
    neither.reflectance_edges = false;
    EXPECT_THROW(AlignToImageEdges(neither, s.camera, s.grey, s.points, s.intensity, &x),
                 std::invalid_argument);
    EdgeAlignOptions bad_gate = TestOptions();
    bad_gate.min_contrast = 1.5;
    EXPECT_THROW(AlignToImageEdges(bad_gate, s.camera, s.grey, s.points, s.intensity, &x),
                 std::invalid_argument);
    const std::vector<float> short_intensity(3, 0.1f);
    EXPECT_THROW(AlignToImageEdges(TestOptions(), s.camera, s.grey, s.points, short_intensity, &x),
                 std::invalid_argument);
  }
}

// Edges prepared before the alignment must give what aligning with the grey image gives, for one
// blur level and for two.
TEST(AlignToImageEdges, PreparedEdgesGiveTheSameAlignment) {
  const SyntheticEdgeScene s = MakeScene();
  for (const std::vector<double>& sigmas : {std::vector<double>{1.0}, {2.0, 0.0}}) {
    EdgeAlignOptions o = TestOptions();
    o.blur_sigmas_px = sigmas;
    const ImageEdges edges = PrepareImageEdges(o, s.grey);
    ASSERT_EQ(edges.blurred.size(), sigmas.size());
    const Rigid3d start = Perturbed(s.gt_cam_from_map, kStartT, kStartR, 3);
    Rigid3d from_grey = start, from_edges = start;
    const EdgeAlignSummary a =
        AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &from_grey);
    const EdgeAlignSummary b =
        AlignToImageEdges(o, s.camera, edges, s.points, s.intensity, &from_edges);
    ASSERT_TRUE(a.aligned && b.aligned) << a.reason << " / " << b.reason;
    EXPECT_EQ(ToPoseBlock(from_grey), ToPoseBlock(from_edges));
    EXPECT_EQ(a.contrast, b.contrast);
    EXPECT_EQ(a.num_points, b.num_points);
  }
  // Neither the alignment nor the preparation changes the caller's image (their blurs once
  // wrote into it), so that aligning twice to one image gives the same pose.
  const cv::Mat before = s.grey.clone();
  EdgeAlignOptions o = TestOptions();
  Rigid3d first = Perturbed(s.gt_cam_from_map, kStartT, kStartR, 4), second = first;
  AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &first);
  PrepareImageEdges(o, s.grey);
  AlignToImageEdges(o, s.camera, s.grey, s.points, s.intensity, &second);
  EXPECT_EQ(cv::norm(before, s.grey, cv::NORM_INF), 0.0);
  EXPECT_EQ(ToPoseBlock(first), ToPoseBlock(second));
  // Each blur is applied to the unblurred field: the second of two equal sigmas blurs no more.
  o.blur_sigmas_px = {2.0, 2.0};
  const ImageEdges twice = PrepareImageEdges(o, s.grey);
  EXPECT_EQ(cv::norm(twice.blurred[0], twice.blurred[1], cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(twice.field, twice.blurred[0], cv::NORM_INF), 0.0);
  // Edges that do not fit the camera or the options are refused.
  o = TestOptions();
  Rigid3d x = s.gt_cam_from_map;
  ImageEdges fewer = PrepareImageEdges(o, s.grey);
  fewer.blurred.clear();
  EXPECT_THROW(AlignToImageEdges(o, s.camera, fewer, s.points, s.intensity, &x),
               std::invalid_argument);
  cv::Mat half;
  cv::resize(s.grey, half, cv::Size(s.grey.cols / 2, s.grey.rows / 2));
  EXPECT_THROW(
      AlignToImageEdges(o, s.camera, PrepareImageEdges(o, half), s.points, s.intensity, &x),
      std::invalid_argument);
  EXPECT_THROW(PrepareImageEdges(o, cv::Mat(4, 4, CV_32FC1, cv::Scalar(0))), std::invalid_argument);
}

// EdgeDistanceField's truncated transform against OpenCV's exact transform of the whole image
// (what it computed until 2026-12-20), capped: on the scene's image, on random edge maps of
// several densities and sizes (narrower than the search's reach too), with caps below, at and
// above the search's limit, a cap between integers, and without any edge.
TEST(EdgeDistanceField, EqualsTheCappedExactTransform) {
  auto reference = [](const cv::Mat& edges, double cap) {
    cv::Mat distance;
    cv::distanceTransform(edges == 0, distance, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
    cv::min(distance, cap, distance);
    return distance;
  };
  // The field from the Canny edges that EdgeDistanceField finds itself.
  auto edges_of = [](const EdgeAlignOptions& o, const cv::Mat& grey) {
    cv::Mat smooth = grey, edges;
    if (o.pre_blur_sigma_px > 0.0) {
      cv::GaussianBlur(grey, smooth, cv::Size(5, 5), o.pre_blur_sigma_px);
    }
    cv::Canny(smooth, edges, o.canny_low, o.canny_high);
    return edges;
  };
  const SyntheticEdgeScene s = MakeScene();
  std::mt19937_64 rng(7);
  for (const double cap : {1.0, 2.5, 5.0, 16.0, 20.0}) {
    EdgeAlignOptions o = TestOptions();
    o.truncate_px = cap;
    const cv::Mat field = EdgeDistanceField(o, s.grey);
    EXPECT_LE(cv::norm(field, reference(edges_of(o, s.grey), cap), cv::NORM_INF), kFieldTolPx)
        << "cap " << cap;
    // Images whose Canny edges are random dots: a white pixel on black is an edge.
    for (const auto& [w, h, density] : {std::tuple{300, 120, 0.002},
                                        {300, 120, 0.05},
                                        {3, 40, 0.05},
                                        {40, 2, 0.1},
                                        {64, 64, 0.0}}) {
      cv::Mat grey(h, w, CV_8U, cv::Scalar(0));
      std::bernoulli_distribution on(density);
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) grey.at<uchar>(y, x) = on(rng) ? 255 : 0;
      }
      o.pre_blur_sigma_px = 0.0;
      const cv::Mat edges = edges_of(o, grey);
      EXPECT_LE(cv::norm(EdgeDistanceField(o, grey), reference(edges, cap), cv::NORM_INF),
                kFieldTolPx)
          << "cap " << cap << ", " << w << "x" << h << ", density " << density;
    }
  }
}

TEST(EdgeAlignOptions, CheckNamesTheKey) {
  EdgeAlignOptions o;
  EXPECT_EQ(test::CheckError(o), "");
  o.blur_sigmas_px.clear();
  EXPECT_NE(test::CheckError(o).find("edge_alignment.blur_sigmas_px"), std::string::npos);
  o = EdgeAlignOptions();
  o.occlusion_window_px = 4;
  EXPECT_NE(test::CheckError(o).find("odd"), std::string::npos);
  o = EdgeAlignOptions();
  o.pair_reach_v_px = -1;
  EXPECT_NE(test::CheckError(o).find("edge_alignment.pair_reach_v_px"), std::string::npos);
  o = EdgeAlignOptions();
  o.pixel_sigma_px = 0.0;
  EXPECT_NE(test::CheckError(o).find("edge_alignment.pixel_sigma_px"), std::string::npos);
  o = EdgeAlignOptions();
  o.max_points = 10;
  EXPECT_NE(test::CheckError(o).find("edge_alignment.max_points"), std::string::npos);
  o = EdgeAlignOptions();
  o.canny_high = 10.0;
  EXPECT_NE(test::CheckError(o).find("edge_alignment.canny_high"), std::string::npos);
}

}  // namespace
}  // namespace lhmap
