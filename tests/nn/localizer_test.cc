// The localizer and the evaluation protocol on the tiny simulated sequence: mechanics with a small
// untrained network, accuracy with the shipped model, reproducibility from a perturbation file,
// and the report files.
#include "lhmap/pipeline/localizer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "lhmap/core/io.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/core/point_map.h"
#include "lhmap/mapping/map_build.h"
#include "lhmap/nn/make_lhmap.h"
#include "lhmap/nn/torch_pose_network.h"
#include "lhmap/pipeline/evaluate.h"
#include "nn_test_util.h"
#include "test_util.h"

namespace lhmap::nn {
namespace {

using pipeline::EvalOptions;
using pipeline::EvalReport;
using pipeline::FrameRun;
using pipeline::LocalizationResult;
using pipeline::LocalizationStatus;
using pipeline::Localizer;
using pipeline::LocalizerMode;
using pipeline::LocalizerOptions;
using pipeline::PassResult;
using pipeline::PassStats;

// The shipped architecture's networks on the CPU.
PoseNetworkSource CpuNetworks(const PoseNetOptions& options = PoseNetOptions::Preset("cpu")) {
  return TorchPoseNetworks(options, TorchRuntimeOptions());
}

const std::string kShippedModel = std::string(LHMAP_SOURCE_DIR) + "/models/posenet_cpu.ckpt";
// The same network fine-tuned on real frames (configs/eval/kitti.yaml, docs/training.md).
const std::string kShippedKittiModel = std::string(LHMAP_SOURCE_DIR) + "/models/posenet_kitti.ckpt";
// That one fine-tuned again for a tracking prior (configs/eval/kitti_tracking.yaml).
const std::string kShippedKittiTrackingModel =
    std::string(LHMAP_SOURCE_DIR) + "/models/posenet_kitti_tracking.ckpt";

// One tiny sequence and its map for the whole suite (the simulation takes a few seconds).
class LocalizerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    test::SimulateTiny(dir_->path(), 4);
    sequence_ = new KittiSequence(dir_->path(), "00");
    map_ = new PointMap(BuildMap(*sequence_, MapBuildOptions(), false));
    WritePcd(*dir_ / "map.pcd", *map_);
  }
  static void TearDownTestSuite() {
    delete map_;
    delete sequence_;
    delete dir_;
  }

  // A localizer with an untrained tiny network (its outputs are arbitrary but deterministic).
  static std::unique_ptr<Localizer> UntrainedLocalizer(LocalizerMode mode,
                                                       int first_solver_pass = 2) {
    const std::string ckpt = *dir_ / "tiny.ckpt";
    if (!std::filesystem::exists(ckpt)) {
      torch::manual_seed(3);
      PoseNet net(test::TinyPoseNetOptions());
      SaveCheckpoint(ckpt, net, 0);
    }
    LocalizerOptions o;
    o.mode = mode;
    o.first_solver_pass = first_solver_pass;
    o.coarse_passes = 0;  // the tiny network has no coarse matching level
    o.models = {ckpt};
    o.resize_scale = 0.3;
    return std::make_unique<Localizer>(o, CpuNetworks(test::TinyPoseNetOptions()), *map_,
                                       sequence_->calibration().Cam2FromVelo());
  }

  // A localizer of the shipped model on the tiny sequence's map.
  static std::unique_ptr<Localizer> ShippedLocalizer(const LocalizerOptions& o) {
    return std::make_unique<Localizer>(o, CpuNetworks(), *map_,
                                       sequence_->calibration().Cam2FromVelo());
  }

  static LocalizerOptions ShippedOptions(LocalizerMode mode) {
    LocalizerOptions o;
    o.mode = mode;
    o.models = {kShippedModel};
    o.resize_scale = 1.0;  // the tiny sequence's images are already at the network's scale
    return o;
  }

  static test::TempDir* dir_;
  static KittiSequence* sequence_;
  static PointMap* map_;
};

test::TempDir* LocalizerTest::dir_ = nullptr;
KittiSequence* LocalizerTest::sequence_ = nullptr;
PointMap* LocalizerTest::map_ = nullptr;

TEST_F(LocalizerTest, OptionsAreChecked) {
  LocalizerOptions o;
  o.models = {"a", "b"};  // neither one nor one per pass
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.models = {"a", "b", "c"};
  EXPECT_NO_THROW(o.Check());
  o.passes = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o = LocalizerOptions();
  o.match_displacement = {12, 6};  // neither one nor one per pass
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.match_displacement = {12, 6, 0};
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.match_displacement = {12, 6, 4};
  EXPECT_NO_THROW(o.Check());
  o.coarse_passes = 4;  // more than the passes
  EXPECT_THROW(o.Check(), std::invalid_argument);
  // The coarse level's passes need a network that has one (the tiny one has not).
  o.coarse_passes = 1;
  EXPECT_NO_THROW(o.Check());
  EXPECT_THROW(Localizer(o, CpuNetworks(test::TinyPoseNetOptions()), *map_, Rigid3d()),
               std::invalid_argument);
  o = LocalizerOptions();
  o.coarse_passes = 0;
  o.models = {*dir_ / "missing.ckpt"};
  EXPECT_THROW(Localizer(o, CpuNetworks(test::TinyPoseNetOptions()), *map_, Rigid3d()), FileError);
}

TEST_F(LocalizerTest, RunsEveryPassWithTimingsAndIsDeterministic) {
  for (const LocalizerMode mode :
       {LocalizerMode::kMlp, LocalizerMode::kCeres, LocalizerMode::kHybrid}) {
    SCOPED_TRACE(EnumToString(mode));
    auto loc = UntrainedLocalizer(mode);
    const Rigid3d gt = sequence_->Cam2FromMap(1);
    const cv::Mat image = sequence_->ReadImage(1);
    const LocalizationResult a = loc->Localize(image, sequence_->camera2(), gt);
    const LocalizationResult b = loc->Localize(image, sequence_->camera2(), gt);
    ASSERT_FALSE(a.passes.empty());
    EXPECT_TRUE(IsFinite(a.cam_from_map));
    EXPECT_TRUE(a.covariance.allFinite());
    EXPECT_GT(a.passes[0].projected_points, 100);
    EXPECT_GT(a.times.network_s, 0.0);
    EXPECT_GT(a.times.preprocess_s, 0.0);
    EXPECT_EQ(a.success, a.reason.empty());  // an untrained network may well diverge
    if (a.reason.empty()) {
      EXPECT_EQ(a.passes.size(), 3u);
    }
    EXPECT_EQ(a.cam_from_map.translation, b.cam_from_map.translation);
    EXPECT_EQ(a.cam_from_map.rotation.coeffs(), b.cam_from_map.rotation.coeffs());
    if (mode == LocalizerMode::kMlp) {
      EXPECT_FALSE(a.passes[0].solver_used);
      // mlp: the estimate is the network's pose of each pass.
      EXPECT_EQ(a.passes[0].cam_from_map.translation, a.passes[0].mlp_cam_from_map.translation);
    } else {
      // With first_solver_pass 2 the first pass takes the network's pose alone.
      EXPECT_FALSE(a.passes[0].solver_used);
      EXPECT_EQ(a.passes[0].correspondences, 0);
      EXPECT_EQ(a.passes[0].cam_from_map.translation, a.passes[0].mlp_cam_from_map.translation);
      const LocalizationResult c =
          UntrainedLocalizer(mode, 1)->Localize(image, sequence_->camera2(), gt);
      ASSERT_FALSE(c.passes.empty());
      EXPECT_GT(c.passes[0].correspondences, 0);
    }
  }
  // The last pass always solves, whatever first_solver_pass says.
  LocalizerOptions one;
  one.mode = LocalizerMode::kHybrid;
  one.passes = 1;
  one.first_solver_pass = 3;
  one.coarse_passes = 0;
  one.models = {*dir_ / "tiny.ckpt"};
  one.resize_scale = 0.3;
  auto localize_frame_1 = [&](const LocalizerOptions& options) {
    Localizer loc(options, CpuNetworks(test::TinyPoseNetOptions()), *map_,
                  sequence_->calibration().Cam2FromVelo());
    return loc.Localize(sequence_->ReadImage(1), sequence_->camera2(), sequence_->Cam2FromMap(1));
  };
  const LocalizationResult s = localize_frame_1(one);
  ASSERT_EQ(s.passes.size(), 1u);
  EXPECT_GT(s.passes[0].correspondences, 50);
  // More correspondences than max_correspondences are thinned out before the solve.
  one.max_correspondences = 50;
  const LocalizationResult t = localize_frame_1(one);
  ASSERT_EQ(t.passes.size(), 1u);
  EXPECT_GT(t.passes[0].correspondences, 0);
  EXPECT_LE(t.passes[0].correspondences, 50);
  one.first_solver_pass = 0;
  EXPECT_THROW(one.Check(), std::invalid_argument);
}

TEST_F(LocalizerTest, OneNetworkPerPass) {
  // a: the shipped model; b: a copy with another image encoder and a shifted translation head.
  const std::string a = kShippedModel, b = *dir_ / "shifted.ckpt";
  {
    PoseNet net(PoseNetOptions::Preset("cpu"));
    LoadCheckpoint(a, net);
    torch::NoGradGuard no_grad;
    for (auto& p : net->named_parameters()) {
      if (p.key() == "fc_t2.bias") p.value().add_(0.3);
      if (p.key().rfind("rgb_stem.", 0) == 0) p.value().mul_(1.1);
    }
    SaveCheckpoint(b, net, 0);
  }
  std::mt19937_64 rng(11);
  const Rigid3d start = test::FixedSizePerturbation(rng, 0.5, 2.0) * sequence_->Cam2FromMap(1);
  auto run = [&](const std::vector<std::string>& models, size_t* networks, int passes = 3,
                 const Rigid3d& from = Rigid3d()) {
    LocalizerOptions o = ShippedOptions(LocalizerMode::kHybrid);
    o.models = models;
    o.passes = passes;
    Localizer loc(o, CpuNetworks(), *map_, sequence_->calibration().Cam2FromVelo());
    *networks = loc.network_count();
    return loc.Localize(sequence_->ReadImage(1), sequence_->camera2(), passes == 3 ? start : from);
  };
  size_t n_shared = 0, n_same = 0, n_two = 0;
  const LocalizationResult shared = run({a}, &n_shared);
  const LocalizationResult same = run({a, a, a}, &n_same);
  const LocalizationResult two = run({a, b, b}, &n_two);
  // A checkpoint named for several passes is loaded once.
  EXPECT_EQ(n_shared, 1u);
  EXPECT_EQ(n_same, 1u);
  EXPECT_EQ(n_two, 2u);
  ASSERT_EQ(shared.passes.size(), 3u) << shared.reason;
  ASSERT_EQ(same.passes.size(), 3u) << same.reason;
  ASSERT_EQ(two.passes.size(), 3u) << two.reason;
  constexpr double kSameRun = 1e-12;
  for (int p = 0; p < 3; ++p) {
    EXPECT_LT(TranslationDistance(same.passes[p].cam_from_map, shared.passes[p].cam_from_map),
              kSameRun);
  }
  // Pass 1 runs a in both; pass 2 runs b, whose MLP pose is another one.
  EXPECT_LT(TranslationDistance(two.passes[0].mlp_cam_from_map, shared.passes[0].mlp_cam_from_map),
            kSameRun);
  constexpr double kShifted = 0.05;  // m; the head's bias moved by 0.3 (in its output's units)
  EXPECT_GT(TranslationDistance(two.passes[1].mlp_cam_from_map, shared.passes[1].mlp_cam_from_map),
            kShifted);
  // Pass 2 encodes the image with b's encoder: b alone from pass 2's start (pass 1's estimate, or
  // its MLP pose where localizer.two_hypotheses took that) gives its MLP pose.
  size_t n_b = 0;
  const Rigid3d pass2_start = two.passes[1].took_mlp_hypothesis ? two.passes[0].mlp_cam_from_map
                                                                : two.passes[0].cam_from_map;
  const LocalizationResult b_alone = run({b}, &n_b, 1, pass2_start);
  ASSERT_EQ(b_alone.passes.size(), 1u);
  EXPECT_LT(TranslationDistance(b_alone.passes[0].mlp_cam_from_map, two.passes[1].mlp_cam_from_map),
            kSameRun);
}

TEST_F(LocalizerTest, GreyImagesReachTheNetwork) {
  // The ablation replaces the camera image: the network's pose changes with it, and the same run
  // twice gives the same poses. The shipped model reads the image (an untrained network's pose
  // hardly depends on it: below float resolution with some BLAS kernels, e.g. OpenBLAS' Haswell
  // ones), so its MLP pose moves by far more than kImageEffect on any BLAS.
  // The shipped pose models (the fine-tuned ones load with the same network options).
  for (const std::string& model : {kShippedModel, kShippedKittiModel, kShippedKittiTrackingModel}) {
    ASSERT_TRUE(std::filesystem::exists(model)) << model;
    LocalizerOptions o = ShippedOptions(LocalizerMode::kMlp);
    o.models = {model};
    auto loc = ShippedLocalizer(o);
    const std::vector<FramePerturbation> perturbations =
        SamplePerturbations({0, 1}, 5, /*max_t_m=*/1.0, /*max_r_deg=*/2.0);
    const auto camera = pipeline::LocalizeFrames(*loc, *sequence_, perturbations, "", false);
    const auto grey = pipeline::LocalizeFrames(*loc, *sequence_, perturbations, "", false, true);
    const auto grey_again =
        pipeline::LocalizeFrames(*loc, *sequence_, perturbations, "", false, true);
    ASSERT_EQ(camera.size(), 2u);
    constexpr double kImageEffect = 1e-3;  // m
    for (size_t i = 0; i < camera.size(); ++i) {
      EXPECT_GT(TranslationDistance(camera[i].result.passes[0].mlp_cam_from_map,
                                    grey[i].result.passes[0].mlp_cam_from_map),
                kImageEffect)
          << model;
      EXPECT_EQ(grey[i].result.cam_from_map.translation,
                grey_again[i].result.cam_from_map.translation)
          << model;
    }
  }
}

TEST_F(LocalizerTest, BadInputsGiveErrorsOrReasons) {
  auto loc = UntrainedLocalizer(LocalizerMode::kHybrid);
  const cv::Mat image = sequence_->ReadImage(0);
  cv::Mat small;
  cv::resize(image, small, cv::Size(100, 50));
  EXPECT_THROW(loc->Localize(small, sequence_->camera2(), sequence_->Cam2FromMap(0)),
               std::invalid_argument);
  // Far from the map: no point projects; a reason, not a crash.
  const Rigid3d far = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0, 5000, 0)) *
                      sequence_->Cam2FromMap(0);
  const LocalizationResult r = loc->Localize(image, sequence_->camera2(), far);
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("no map near this pose"), std::string::npos) << r.reason;
  EXPECT_EQ(r.status, LocalizationStatus::kNoMap);
  // A NaN prior.
  Rigid3d nan = sequence_->Cam2FromMap(0);
  nan.translation.x() = std::nan("");
  const LocalizationResult n = loc->Localize(image, sequence_->camera2(), nan);
  EXPECT_FALSE(n.success);
  EXPECT_NE(n.reason.find("not finite"), std::string::npos);
  EXPECT_EQ(n.status, LocalizationStatus::kBadPrior);
}

// The shipped model on a sequence it never saw, from the protocol's iteration-1 range: the errors
// shrink and the covariance is finite. The bounds are what the shipped model reaches (README,
// docs/training.md), far from the targets: a regression in the localizer or a broken model fails
// them.
TEST_F(LocalizerTest, ShippedModelShrinksTheErrorOnTheTinySequence) {
  ASSERT_TRUE(std::filesystem::exists(kShippedModel)) << kShippedModel;
  Localizer loc(ShippedOptions(LocalizerMode::kHybrid), CpuNetworks(), *map_,
                sequence_->calibration().Cam2FromVelo());
  const std::vector<FramePerturbation> perturbations =
      SamplePerturbations({0, 1, 2, 3}, 7, /*max_t_m=*/2.0, /*max_r_deg=*/10.0);
  const std::vector<FrameRun> runs =
      pipeline::LocalizeFrames(loc, *sequence_, perturbations, "", false);
  const PassStats initial = pipeline::ComputePassStats(runs, 0);
  const PassStats final_pass = pipeline::ComputePassStats(runs, 3);
  // Medians over the 4 frames (one frame's outlier moves a mean of 4 a lot). The bound leaves
  // room for other CPUs' numerics.
  constexpr double kRotationShrink = 0.9;  // the median rotation error drops by 10% at least
  EXPECT_LT(final_pass.median_t_m, initial.median_t_m)
      << initial.median_t_m << " -> " << final_pass.median_t_m;
  EXPECT_LT(final_pass.median_r_deg, kRotationShrink * initial.median_r_deg)
      << initial.median_r_deg << " -> " << final_pass.median_r_deg;
  for (const FrameRun& r : runs) {
    EXPECT_TRUE(r.result.covariance.allFinite());
    EXPECT_GT(r.result.covariance.diagonal().minCoeff(), 0.0);
  }
}

// localizer.two_hypotheses with the shipped model: pass 2 runs from pass 1's solve and from its
// MLP pose, and keeps the run whose solve has the larger inlier ratio; each is what a one-pass
// localizer from that start gives. Beyond the distance threshold only.
TEST_F(LocalizerTest, TwoHypothesesKeepThePassTwoRunWithMoreInliers) {
  ASSERT_TRUE(std::filesystem::exists(kShippedModel)) << kShippedModel;
  LocalizerOptions o = ShippedOptions(LocalizerMode::kHybrid);
  o.edge_alignment.enabled = false;       // pass 2 is compared with one-pass runs
  o.two_hypotheses_min_distance_m = 0.0;  // always both
  auto both = ShippedLocalizer(o);
  o.two_hypotheses = false;
  auto solve_only = ShippedLocalizer(o);
  o.two_hypotheses = true;
  o.two_hypotheses_min_distance_m = 1e4;  // never both
  auto never = ShippedLocalizer(o);
  // Pass 2 alone: one solving pass without the coarse level.
  o.passes = 1;
  o.coarse_passes = 0;
  o.two_hypotheses = false;
  auto pass2 = ShippedLocalizer(o);
  auto ratio = [](const PassResult& p) {
    return static_cast<double>(p.inliers) / std::max(1, p.correspondences);
  };
  const std::vector<FramePerturbation> perturbations =
      SamplePerturbations({0, 1, 2, 3}, 9, /*max_t_m=*/2.0, /*max_r_deg=*/10.0);
  int mlp_taken = 0;
  for (const FramePerturbation& fp : perturbations) {
    SCOPED_TRACE(fp.frame);
    const cv::Mat image = sequence_->ReadImage(fp.frame);
    const Rigid3d start = fp.delta * sequence_->Cam2FromMap(fp.frame);
    const LocalizationResult r = both->Localize(image, sequence_->camera2(), start);
    const LocalizationResult a = solve_only->Localize(image, sequence_->camera2(), start);
    const LocalizationResult n = never->Localize(image, sequence_->camera2(), start);
    ASSERT_EQ(r.passes.size(), 3u) << r.reason;
    ASSERT_EQ(a.passes.size(), 3u) << a.reason;
    ASSERT_TRUE(r.passes[0].solver_used);
    EXPECT_EQ(r.passes[0].hypotheses, 1);
    EXPECT_EQ(r.passes[1].hypotheses, 2);
    EXPECT_EQ(n.passes[1].hypotheses, 1);
    EXPECT_EQ(n.cam_from_map.translation, a.cam_from_map.translation);
    const LocalizationResult from_solve =
        pass2->Localize(image, sequence_->camera2(), r.passes[0].cam_from_map);
    const LocalizationResult from_mlp =
        pass2->Localize(image, sequence_->camera2(), r.passes[0].mlp_cam_from_map);
    const bool mlp_wins = ratio(from_mlp.passes[0]) > ratio(from_solve.passes[0]);
    EXPECT_EQ(r.passes[1].took_mlp_hypothesis, mlp_wins);
    const LocalizationResult& kept = mlp_wins ? from_mlp : from_solve;
    EXPECT_EQ(r.passes[1].cam_from_map.translation, kept.passes[0].cam_from_map.translation);
    EXPECT_EQ(r.passes[1].inliers, kept.passes[0].inliers);
    if (!mlp_wins) {
      EXPECT_EQ(r.cam_from_map.translation, a.cam_from_map.translation);
    }
    mlp_taken += mlp_wins;
  }
  std::printf("pass 2 took pass 1's MLP pose in %d of 4 frames\n", mlp_taken);
}

// A solve that moves the estimate further than max_pass_step_m, where the pass's MLP pose does
// not, is dropped: the pass takes the MLP pose and the passes go on. Where the MLP pose moves
// that far too, the localization stops as diverged. The limit is set between the two steps of a
// pass 1 seen with the default limit.
TEST_F(LocalizerTest, ASolveThatRunsOffIsDroppedForTheMlpPose) {
  ASSERT_TRUE(std::filesystem::exists(kShippedModel)) << kShippedModel;
  LocalizerOptions o = ShippedOptions(LocalizerMode::kHybrid);
  o.edge_alignment.enabled = false;
  o.two_hypotheses = false;
  auto reference = ShippedLocalizer(o);
  const std::vector<FramePerturbation> perturbations =
      SamplePerturbations({0, 1, 2, 3}, 11, /*max_t_m=*/2.0, /*max_r_deg=*/10.0);
  for (const FramePerturbation& fp : perturbations) {
    const cv::Mat image = sequence_->ReadImage(fp.frame);
    const Rigid3d start = fp.delta * sequence_->Cam2FromMap(fp.frame);
    const LocalizationResult r = reference->Localize(image, sequence_->camera2(), start);
    ASSERT_FALSE(r.passes.empty()) << r.reason;
    const PassResult& first = r.passes[0];
    ASSERT_TRUE(first.solver_used);
    EXPECT_FALSE(first.solve_ran_off);
    const double solve_step = ComputePoseError(first.cam_from_map, start).translation_m;
    const double mlp_step = ComputePoseError(first.mlp_cam_from_map, start).translation_m;
    if (solve_step < mlp_step + 0.05) continue;  // need a solve that moved further than the MLP
    SCOPED_TRACE(fp.frame);
    LocalizerOptions tight = o;
    tight.max_pass_step_m = 0.5 * (solve_step + mlp_step);
    const LocalizationResult d =
        ShippedLocalizer(tight)->Localize(image, sequence_->camera2(), start);
    ASSERT_EQ(d.passes.size(), 3u) << d.reason;
    EXPECT_TRUE(d.passes[0].solve_ran_off);
    EXPECT_FALSE(d.passes[0].solver_used);
    EXPECT_EQ(d.passes[0].cam_from_map.translation, first.mlp_cam_from_map.translation);
    EXPECT_NE(d.status, LocalizationStatus::kDiverged) << d.reason;
    tight.max_pass_step_m = 0.5 * mlp_step;  // the MLP pose runs off too
    const LocalizationResult f =
        ShippedLocalizer(tight)->Localize(image, sequence_->camera2(), start);
    EXPECT_EQ(f.status, LocalizationStatus::kDiverged);
    ASSERT_EQ(f.passes.size(), 1u);
    EXPECT_FALSE(f.passes[0].solve_ran_off);
    return;
  }
  FAIL() << "no pass 1 whose solve moved further than its MLP pose";
}

// Edge alignment runs after the last pass's solve only, where that solve passed the inlier check:
// that pass keeps the solve's pose as before_edge_alignment, exactly what the localizer without it
// returns, and the result is the aligned pose (or the solve's where a guard kept it); mode mlp
// never runs it.
TEST_F(LocalizerTest, EdgeAlignmentFollowsTheLastSolveOnly) {
  ASSERT_TRUE(std::filesystem::exists(kShippedModel)) << kShippedModel;
  LocalizerOptions o = ShippedOptions(LocalizerMode::kHybrid);
  ASSERT_TRUE(o.edge_alignment.enabled);  // the default
  auto with = ShippedLocalizer(o);
  o.edge_alignment.enabled = false;
  auto without = ShippedLocalizer(o);
  auto mlp = ShippedLocalizer(ShippedOptions(LocalizerMode::kMlp));
  const std::vector<FramePerturbation> perturbations =
      SamplePerturbations({0, 1, 2, 3}, 7, /*max_t_m=*/2.0, /*max_r_deg=*/10.0);
  int aligned = 0;
  for (const FramePerturbation& fp : perturbations) {
    SCOPED_TRACE(fp.frame);
    const cv::Mat image = sequence_->ReadImage(fp.frame);
    const Rigid3d start = fp.delta * sequence_->Cam2FromMap(fp.frame);
    const LocalizationResult r = with->Localize(image, sequence_->camera2(), start);
    const LocalizationResult w = without->Localize(image, sequence_->camera2(), start);
    ASSERT_EQ(r.passes.size(), 3u) << r.reason;
    EXPECT_FALSE(r.passes[0].edge_alignment_ran);
    EXPECT_FALSE(r.passes[1].edge_alignment_ran);
    EXPECT_FALSE(w.passes.back().edge_alignment_ran);
    const PassResult& last = r.passes.back();
    if (w.status == LocalizationStatus::kLowInliers) {  // a flagged solve is not refined
      EXPECT_FALSE(last.edge_alignment_ran);
      EXPECT_EQ(r.cam_from_map.translation, w.cam_from_map.translation);
      continue;
    }
    ASSERT_TRUE(last.edge_alignment_ran) << w.reason;
    EXPECT_EQ(last.before_edge_alignment.translation, w.cam_from_map.translation);
    EXPECT_EQ(r.cam_from_map.translation, last.cam_from_map.translation);
    if (last.edge_aligned) {
      ++aligned;
      EXPECT_GE(last.edge_points, o.edge_alignment.min_points);
      EXPECT_LE(ComputePoseError(r.cam_from_map, w.cam_from_map).translation_m,
                o.edge_alignment.max_step_m);
    } else {
      EXPECT_EQ(r.cam_from_map.translation, w.cam_from_map.translation);
    }
    EXPECT_EQ(r.success, w.success);
    EXPECT_EQ(r.covariance, w.covariance);
    EXPECT_FALSE(
        mlp->Localize(image, sequence_->camera2(), start).passes.back().edge_alignment_ran);
  }
  EXPECT_GT(aligned, 0);
}

TEST_F(LocalizerTest, EvaluateWritesParsableReportsAndAPerturbationFileReproducesIt) {
  EvalOptions e;
  e.dataset = dir_->path();
  e.map = *dir_ / "map.pcd";
  e.modes = {LocalizerMode::kHybrid, LocalizerMode::kMlp};
  e.max_t_m = 1.0;
  e.max_r_deg = 2.0;
  e.overlays = 2;
  e.out_dir = *dir_ / "eval1";
  LocalizerOptions o = ShippedOptions(LocalizerMode::kHybrid);
  o.passes = 2;
  const EvalReport first = pipeline::Evaluate(e, o, CpuNetworks(), false);
  ASSERT_EQ(first.runs.size(), 2u);
  EXPECT_EQ(first.runs[0].passes.size(), 3u);  // initial + 2 passes
  for (const char* f :
       {"report.md", "report.json", "perturbations.csv", "cdf_translation.png", "cdf_rotation.png",
        "hybrid_errors.csv", "hybrid_poses.txt", "mlp_errors.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(e.out_dir + "/" + f)) << f;
  }
  const nlohmann::json j = nlohmann::json::parse(ReadTextFile(first.json_path));
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["iterations"].size(), 3u);
  EXPECT_EQ(j["runs"][0]["frames"], 4);
  EXPECT_GE(j["runs"][0]["time_ms"]["total"]["p95"].get<double>(),
            j["runs"][0]["time_ms"]["total"]["median"].get<double>());
  EXPECT_EQ(ReadKittiPoses(e.out_dir + "/hybrid_poses.txt").size(), 4u);
  EXPECT_EQ(ReadPerturbations(first.perturbations_path).size(), 4u);
  // Edge alignment (hybrid only): the last pass before it, as a table row and in the JSON.
  EXPECT_TRUE(j["runs"][0].contains("before_edge_alignment"));
  EXPECT_FALSE(j["runs"][1].contains("before_edge_alignment"));
  EXPECT_GE(j["runs"][0]["edge_aligned_rate"].get<double>(), 0.0);
  EXPECT_LE(j["runs"][0]["edge_aligned_rate"].get<double>(), 1.0);
  EXPECT_EQ(j["runs"][1]["edge_aligned_rate"].get<double>(), 0.0);
  EXPECT_NE(first.table_markdown.find("| hybrid | 2, before edge alignment |"), std::string::npos);
  // Per-axis medians: three each, within the perturbation's range; the table has its header and
  // two rows per run (initial, last pass).
  const auto& initial = j["runs"][0]["iterations"][0];
  ASSERT_EQ(initial["median_abs_translation_m_xyz"].size(), 3u);
  ASSERT_EQ(initial["median_abs_rotation_deg_xyz"].size(), 3u);
  for (int k = 0; k < 3; ++k) {
    EXPECT_GE(initial["median_abs_translation_m_xyz"][k].get<double>(), 0.0);
    EXPECT_LE(initial["median_abs_translation_m_xyz"][k].get<double>(), 2.0 + 1e-9);  // +-2 m
  }
  EXPECT_NE(ReadTextFile(first.report_path).find("Errors per axis"), std::string::npos);
  EXPECT_EQ(std::count(first.axes_markdown.begin(), first.axes_markdown.end(), '\n'), 2 + 2 * 2);

  // The same perturbation file in another folder: the same errors, to the last digit.
  EvalOptions again = e;
  again.perturbations = first.perturbations_path;
  again.seed = 999;  // ignored with a file
  again.out_dir = *dir_ / "eval2";
  again.report = "html";
  again.overlays = 0;
  const EvalReport second = pipeline::Evaluate(again, o, CpuNetworks(), false);
  EXPECT_EQ(ReadTextFile(e.out_dir + "/hybrid_errors.csv"),
            ReadTextFile(again.out_dir + "/hybrid_errors.csv"));
  EXPECT_EQ(ReadTextFile(e.out_dir + "/mlp_poses.txt"),
            ReadTextFile(again.out_dir + "/mlp_poses.txt"));
  EXPECT_TRUE(std::filesystem::exists(again.out_dir + "/report.html"));
  EXPECT_EQ(first.table_markdown, second.table_markdown);
}

// Determinism on CPU: the same seeds give the same simulation, map, LHMap and evaluation numbers.
TEST(Determinism, SameSeedSameSimulationMapLHMapAndEvaluation) {
  ASSERT_TRUE(std::filesystem::exists(kShippedModel)) << kShippedModel;
  struct Products {
    std::string image, scan, errors, poses;
    PointMap map;
    std::vector<uint32_t> lhmap_ids;
  };
  test::TempDir dir;
  auto produce = [&](const std::string& name) {
    Products p;
    const std::string root = dir / name;
    test::SimulateTiny(root, 3);
    const KittiSequence seq(root, "00");
    p.image = ReadTextFile(seq.image_path(2));
    p.scan = ReadTextFile(seq.scan_path(2));
    SampleOptions s;
    s.resize_scale = 1.0;
    s.max_t_m = s.max_r_deg = 0.0;
    const SequenceSamples samples(root, "00", "", s);
    p.map = samples.map();
    MakeLHMapOptions m;
    m.select = "random";
    m.points_per_frame = 500;
    const LHMapFile lhmap =
        MakeLHMap(samples, "", LHMapNetOptions(), PoseNetOptions::Preset("cpu"), m, false);
    p.lhmap_ids = lhmap.source_index;
    WriteLHMap(root + "/s.lhmap", lhmap);
    EvalOptions e;
    e.dataset = root;
    e.map = root + "/s.lhmap";
    e.modes = {LocalizerMode::kHybrid};
    e.overlays = 0;
    e.out_dir = root + "/eval";
    LocalizerOptions o;
    o.models = {kShippedModel};
    o.resize_scale = 1.0;
    pipeline::Evaluate(e, o, CpuNetworks(), false);
    p.errors = ReadTextFile(e.out_dir + "/hybrid_errors.csv");
    p.poses = ReadTextFile(e.out_dir + "/hybrid_poses.txt");
    return p;
  };
  const Products a = produce("a"), b = produce("b");
  EXPECT_EQ(a.image, b.image);
  EXPECT_EQ(a.scan, b.scan);
  ASSERT_EQ(a.map.size(), b.map.size());
  EXPECT_TRUE(a.map.points == b.map.points);
  EXPECT_EQ(a.lhmap_ids, b.lhmap_ids);
  EXPECT_FALSE(a.lhmap_ids.empty());
  EXPECT_EQ(a.errors, b.errors);
  EXPECT_EQ(a.poses, b.poses);
}

}  // namespace
}  // namespace lhmap::nn
