// Training data and the training loop on the tiny simulated sequence.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lhmap/core/config.h"
#include "lhmap/core/io.h"
#include "lhmap/nn/train.h"
#include "lhmap/nn/training_data.h"
#include "lhmap/sim/simulator.h"
#include "lhmap/solver/refine.h"
#include "nn_test_util.h"
#include "test_util.h"

namespace lhmap::nn {
namespace {

TEST(TrainingData, FlowTargetOfAKnownTransform) {
  const PinholeCamera camera(100.0, 100.0, 50.0, 40.0, 100, 80);
  const std::vector<Eigen::Vector3f> points = {{0.0f, 0.0f, 10.0f}, {1.0f, 0.5f, 5.0f}};
  ProjectionOptions no_filter;
  no_filter.occlusion_filter = false;
  const DepthImage depth = ProjectPoints(points, camera, no_filter);
  // Shift by 0.1 m along x: a point at depth z moves by fx * 0.1 / z pixels.
  const Rigid3d correction(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0.0, 0.0));
  cv::Mat flow, mask;
  ComputeFlowTarget(depth, points, correction, &flow, &mask);
  EXPECT_NEAR(flow.at<cv::Vec2f>(40, 50)[0], 1.0f, 1e-4);
  EXPECT_NEAR(flow.at<cv::Vec2f>(40, 50)[1], 0.0f, 1e-4);
  // (1, 0.5, 5) projects to (70, 50); moved to (1.1, 0.5, 5): u = 72.
  EXPECT_NEAR(flow.at<cv::Vec2f>(50, 70)[0], 2.0f, 1e-4);
  EXPECT_EQ(mask.at<float>(50, 70), 1.0f);
  EXPECT_EQ(cv::countNonZero(mask), 2);
}

// With a perfect flow the 3D-2D solve must land on the true pose (float inputs).
constexpr double kOracleTranslationTolM = 1e-3;
constexpr double kOracleRotationTolDeg = 1e-3;

TEST(TrainingData, TheFlowTargetAsTheLocalizersCorrespondencesGivesTheTruePose) {
  // The training target's flow and the localizer's use of the network's flow agree: the target,
  // turned into correspondences as the localizer turns its flow, makes the solver land on the
  // true pose from a perturbed one (a sign or pixel-convention slip would not).
  const PinholeCamera camera(360.0, 360.0, 320.0, 96.0, 640, 192);  // the cpu preset's scale
  const Rigid3d gt(
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.1, 1.0, 0.2).normalized())),
      Eigen::Vector3d(4.0, -1.0, 20.0));
  const Rigid3d delta(Eigen::Quaterniond(Eigen::AngleAxisd(
                          4.0 * M_PI / 180.0, Eigen::Vector3d(0.3, -1.0, 0.5).normalized())),
                      Eigen::Vector3d(0.8, -0.3, 1.2));
  const Rigid3d init = delta * gt;
  const Rigid3d correction = gt * init.Inverse();  // gt = correction * init
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<Eigen::Vector3f> map_points, in_init;
  std::vector<uint32_t> map_ids;
  for (uint32_t i = 0; i < 3000; ++i) {
    const Eigen::Vector3d in_gt =
        camera.BackProject({640.0 * unit(rng), 192.0 * unit(rng)}, 5.0 + 35.0 * unit(rng));
    const Eigen::Vector3d x = gt.Inverse() * in_gt;
    map_points.push_back(x.cast<float>());
    in_init.push_back((init * x).cast<float>());
    map_ids.push_back(i);
  }
  const DepthImage depth = ProjectPoints(in_init, camera, ProjectionOptions());
  cv::Mat flow, mask;
  ComputeFlowTarget(depth, in_init, correction, &flow, &mask);
  cv::Mat xy[2];
  cv::split(flow, xy);
  FlowPlanes planes;
  planes.x = xy[0].ptr<float>();
  planes.y = xy[1].ptr<float>();
  planes.heat = mask.ptr<float>();  // no target: weight 0
  planes.stride = camera.width;
  std::vector<Correspondence> correspondences;
  FlowCorrespondences(depth, map_points, map_ids, planes, 1e4, &correspondences);
  ASSERT_EQ(correspondences.size(), depth.occupied.size());
  ASSERT_GT(correspondences.size(), 1000u);

  RefinerOptions options;
  options.compute_covariance = false;
  Rigid3d estimate = init;
  const RefinementSummary s =
      RefinePose(options, camera, correspondences, PosePrior{}, &estimate, nullptr);
  ASSERT_TRUE(s.success) << s.reason;
  const PoseError before = ComputePoseError(init, gt), after = ComputePoseError(estimate, gt);
  EXPECT_GT(before.translation_m, 1.0);
  EXPECT_LT(after.translation_m, kOracleTranslationTolM);
  EXPECT_LT(after.rotation_deg, kOracleRotationTolDeg);

  FlowPlanes narrow = planes;
  narrow.stride = camera.width - 1;
  EXPECT_THROW(FlowCorrespondences(depth, map_points, map_ids, narrow, 1e4, &correspondences),
               std::invalid_argument);

  // Long flows are dropped, the rest kept as they are.
  FlowCorrespondences(depth, map_points, map_ids, planes, 20.0, &correspondences);
  EXPECT_LT(correspondences.size(), depth.occupied.size());
  EXPECT_GT(correspondences.size(), 0u);
  for (const Correspondence& c : correspondences) {
    const Eigen::Vector2d p = camera.Project(init * c.point_in_map);
    EXPECT_LE((c.target_px - p).norm(), 20.0 + 1.0);  // + the pixel's rounding
  }

  // A maximum count keeps what ThinOutEvenly keeps of them all, element for element.
  for (const int max : {1, 7, 250, static_cast<int>(correspondences.size()), 100000}) {
    std::vector<Correspondence> thinned = correspondences, capped;
    ThinOutEvenly(max, &thinned);
    FlowCorrespondences(depth, map_points, map_ids, planes, 20.0, &capped, max);
    ASSERT_EQ(capped.size(), thinned.size()) << max;
    for (size_t i = 0; i < capped.size(); ++i) {
      EXPECT_EQ(capped[i].point_in_map, thinned[i].point_in_map) << max << " " << i;
      EXPECT_EQ(capped[i].target_px, thinned[i].target_px) << max << " " << i;
      EXPECT_EQ(capped[i].weight, thinned[i].weight) << max << " " << i;
    }
  }
}

// The numbers of the last row of a log.csv.
std::vector<double> LastLogRow(const std::string& path) {
  const std::string log = ReadTextFile(path);
  std::stringstream row(log.substr(log.rfind('\n', log.size() - 2) + 1));
  std::vector<double> fields;
  for (std::string field; std::getline(row, field, ',');) fields.push_back(std::stod(field));
  return fields;
}

class TinySequenceTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    test::SimulateTiny(dir_->path());
  }
  static void TearDownTestSuite() { delete dir_; }
  // One epoch of two batches of 2 over the tiny sequence, without validation.
  static TrainOptions TinyTraining() {
    TrainOptions t;
    t.dataset = dir_->path();
    t.train_sequences = {"00"};
    t.val_frames = 0;
    t.batch_size = 2;
    t.epochs = 1;
    return t;
  }
  // Samples at the tiny network's scale.
  static SampleOptions TinySamples() {
    SampleOptions s;
    s.resize_scale = 0.3;
    return s;
  }
  static test::TempDir* dir_;
};
test::TempDir* TinySequenceTest::dir_ = nullptr;

TEST_F(TinySequenceTest, SamplesHaveTheInputSizeAndAConsistentTarget) {
  SampleOptions o;
  o.input_height = 64;
  o.input_width = 192;
  o.resize_scale = 0.3;
  const SequenceSamples samples(dir_->path(), "00", "", o);
  std::mt19937_64 rng(3);
  for (int k = 0; k < 4; ++k) {
    const TrainingSample s = samples.Build(k, rng, /*augment=*/false);
    EXPECT_EQ(s.rgb.rows, 64);
    EXPECT_EQ(s.rgb.cols, 192);
    EXPECT_EQ(s.rgb.type(), CV_32FC3);
    EXPECT_EQ(s.depth.size(), s.rgb.size());
    EXPECT_GT(cv::countNonZero(s.depth), 100);
    EXPECT_GT(cv::countNonZero(s.flow_mask), 100);
    // correction * init = gt.
    EXPECT_LT(TranslationDistance(s.correction * s.init_cam_from_map, s.gt_cam_from_map), 1e-9);
    EXPECT_LT(RotationAngle(s.correction * s.init_cam_from_map, s.gt_cam_from_map), 1e-9);
    // Within the protocol's ranges: +-2 m per axis, +-10 deg per Euler angle.
    EXPECT_LE(s.correction.translation.cwiseAbs().maxCoeff(), 2.0 + 1e-9);
  }
  // Same seed, same sample; augmentation draws flips.
  std::mt19937_64 a(9), b(9);
  EXPECT_EQ(cv::norm(samples.Build(1, a, true).rgb, samples.Build(1, b, true).rgb), 0.0);
}

TEST_F(TinySequenceTest, TrainingWritesCheckpointLogsAndResumes) {
  test::TempDir out;
  TrainOptions t = TinyTraining();
  t.val_sequence = "00";
  t.val_frames = 2;
  t.out_dir = out.path();
  const PoseNetOptions n = test::TinyPoseNetOptions();
  SampleOptions s = TinySamples();
  TorchRuntimeOptions runtime;
  const TrainResult first = Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
  EXPECT_EQ(first.steps, 2);  // 5 frames / batch 2
  ASSERT_EQ(first.validation.size(), 1u);
  EXPECT_EQ(first.validation[0].frames, 2);
  for (const char* f : {"checkpoint.ckpt", "log.csv", "validation.csv", "loss.png"}) {
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
  t.epochs = 2;
  t.resume = true;
  const TrainResult second = Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
  EXPECT_EQ(second.steps, 4);  // continued from step 2
  EXPECT_EQ(first.start_step, 0);
  EXPECT_EQ(second.start_step, 2);
  // Resumed at the end: nothing to train, the files stay as they were.
  const std::string log_before = ReadTextFile(out / "log.csv");
  const TrainResult done = Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
  EXPECT_EQ(done.steps, 4);
  EXPECT_EQ(done.start_step, 4);
  EXPECT_EQ(ReadTextFile(out / "log.csv"), log_before);
  // The resumed run's files hold the whole history: steps 1 to 4, seconds counting on, and both
  // epochs' validations.
  const std::vector<std::string> log = SplitLines(ReadTextFile(out / "log.csv"));
  ASSERT_EQ(log.size(), 5u);  // header + 4 steps
  double last_seconds = 0.0;
  for (int k = 1; k <= 4; ++k) {
    EXPECT_EQ(log[k].rfind(std::to_string(k) + ",", 0), 0u) << log[k];
    std::vector<std::string> fields;
    std::stringstream ls(log[k]);
    for (std::string f; std::getline(ls, f, ',');) fields.push_back(f);
    ASSERT_EQ(fields.size(), 10u) << log[k];
    EXPECT_GE(std::stod(fields[6]), last_seconds) << log[k];
    last_seconds = std::stod(fields[6]);
  }
  ASSERT_EQ(second.validation.size(), 2u);
  EXPECT_EQ(second.validation[0].epoch, 0);
  EXPECT_EQ(second.validation[1].epoch, 1);
  constexpr double kCsvRounding = 1e-6;  // validation.csv keeps 6 decimals
  EXPECT_NEAR(second.validation[0].median_translation_m, first.validation[0].median_translation_m,
              kCsvRounding);
  const std::vector<std::string> val = SplitLines(ReadTextFile(out / "validation.csv"));
  ASSERT_EQ(val.size(), 3u);
  EXPECT_EQ(val[1].rfind("0,2,", 0), 0u) << val[1];
  EXPECT_EQ(val[2].rfind("1,2,", 0), 0u) << val[2];
  // A resumed run takes the config's learning rate, not the one in the checkpoint's optimizer
  // state: at a negligible rate two more steps leave the weights as they were.
  PoseNet before(n), after(n);
  LoadCheckpoint(out / "model.ckpt", before);
  t.epochs = 3;
  t.learning_rate = 1e-12;
  EXPECT_EQ(Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, 6);
  LoadCheckpoint(out / "model.ckpt", after);
  constexpr double kNoStep = 1e-8;  // Adam's steps are about the learning rate: 1e-4 by default
  double moved = 0.0;
  for (const auto& p : before->named_parameters()) {
    moved = std::max(moved,
                     (p.value() - after->named_parameters()[p.key()]).abs().max().item<double>());
  }
  EXPECT_LT(moved, kNoStep);
  t.learning_rate = TrainOptions().learning_rate;
  // A damaged earlier log is named, with its line, instead of being overwritten.
  WriteTextFileAtomically(out / "log.csv", ReadTextFile(out / "log.csv") + "7,3,x,0,0,0,0,0,0\n");
  t.epochs = 4;
  try {
    Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
    ADD_FAILURE() << "a damaged log.csv was accepted";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("log.csv:8"), std::string::npos) << e.what();
  }
  // The LHMap generation network trains through the same loop, with shared-weight noise levels.
  test::TempDir lhmap_out;
  t.model = "lhmap";
  t.resume = false;
  t.epochs = 1;
  t.out_dir = lhmap_out.path();
  s.noise_levels = {2.0, 10.0, 0.6, 1.0};
  LHMapNetOptions l = test::TinyLHMapNetOptions();
  l.top_n = 200;
  const TrainResult mapping = Train(t, n, l, LossOptions(), s, runtime, false);
  EXPECT_EQ(mapping.steps, 2);
  EXPECT_TRUE(std::filesystem::exists(lhmap_out / "checkpoint.ckpt"));
  // Its localization stage starts from a PoseNet's weights and stays frozen (freeze), while the
  // heat learns: the stage keeps the PoseNet's values bit for bit, the heat head moves.
  test::TempDir frozen_out;
  t.out_dir = frozen_out.path();
  t.init_localization_from = out / "model.ckpt";
  t.freeze = {"localization"};
  t.learning_rate = 1e-2;
  EXPECT_EQ(Train(t, n, l, LossOptions(), s, runtime, false).steps, 2);
  PoseNet posenet(n);
  LoadCheckpoint(out / "model.ckpt", posenet);
  torch::manual_seed(static_cast<uint64_t>(t.seed));
  LHMapNet untrained(l, n);  // the initial values Train started from (the same seed)
  LHMapNet frozen(l, n);
  LoadModuleCheckpoint(frozen_out / "model.ckpt", *frozen, LHMapNetIdentity(l, n));
  const auto posenet_weights = posenet->named_parameters();
  const auto initial = untrained->named_parameters();
  int stage_parameters = 0;
  // The largest change of the heat head's weights from their initial values.
  auto heat_moved = [&](LHMapNet& trained) {
    double moved = 0;
    for (const auto& p : trained->named_parameters()) {
      if (p.key().rfind("heat_head.", 0) == 0) {
        moved = std::max(moved, (p.value() - *initial.find(p.key())).abs().max().item<double>());
      }
    }
    return moved;
  };
  for (const auto& p : frozen->named_parameters()) {
    if (p.key().rfind("localization.", 0) == 0) {
      const torch::Tensor* v = posenet_weights.find(p.key().substr(13));
      ASSERT_NE(v, nullptr) << p.key();
      EXPECT_TRUE(p.value().equal(*v)) << p.key();
      ++stage_parameters;
    }
  }
  EXPECT_EQ(stage_parameters, static_cast<int>(posenet_weights.size()));
  EXPECT_GT(heat_moved(frozen), 1e-4);
  // With Eq. LOSS_1 weighted to nothing, the heat learns from its per-point target alone, and not
  // at all without it (no weight decay: Adam would turn its tiny gradient into full steps).
  t.weight_decay = 0.0;
  auto heat_moved_by_target = [&](double weight) {
    LossOptions target_only;
    target_only.alpha = 0.0;
    target_only.beta = 0.0;
    target_only.heat_target_weight = weight;
    test::TempDir dir;
    t.out_dir = dir.path();
    EXPECT_EQ(Train(t, n, l, target_only, s, runtime, false).steps, 2);
    LHMapNet trained(l, n);
    LoadModuleCheckpoint(dir / "model.ckpt", *trained, LHMapNetIdentity(l, n));
    return heat_moved(trained);
  };
  EXPECT_GT(heat_moved_by_target(1.0), 1e-4);
  EXPECT_EQ(heat_moved_by_target(0.0), 0.0);
  t.out_dir = frozen_out.path();
  t.weight_decay = TrainOptions().weight_decay;
  t.freeze = {"no_such_module"};
  EXPECT_THROW(Train(t, n, l, LossOptions(), s, runtime, false), std::invalid_argument);
  t.freeze = {"localization"};
  t.train_only = {"heat_head"};  // the two are each other's complement: not both
  EXPECT_THROW(Train(t, n, l, LossOptions(), s, runtime, false), std::invalid_argument);
  t.train_only.clear();
  t.freeze.clear();
  t.model = "posenet";  // a PoseNet has no localization stage to start
  EXPECT_THROW(Train(t, n, l, LossOptions(), s, runtime, false), std::invalid_argument);
  t.model = "lhmap";
  t.init_localization_from.clear();
  t.learning_rate = TrainOptions().learning_rate;
  t.out_dir = lhmap_out.path();
  // A PoseNet cannot resume from an LHMap network's checkpoint.
  t.model = "posenet";
  t.resume = true;
  EXPECT_THROW(Train(t, n, l, LossOptions(), s, runtime, false), FileError);
  t.resume = false;
  t.train_maps = {"a.pcd", "b.pcd"};
  EXPECT_THROW(Train(t, n, l, LossOptions(), s, runtime, false), std::invalid_argument);
}

TEST_F(TinySequenceTest, TheValidationSeedFixesTheValidationPerturbations) {
  // Two runs of other sample seeds from the same weights, at a negligible learning rate: they
  // validate on the same perturbations (the same medians) only when val_seed is set.
  test::TempDir base_out, run_out;
  TrainOptions t = TinyTraining();
  t.out_dir = base_out.path();
  const PoseNetOptions n = test::TinyPoseNetOptions();
  const SampleOptions s = TinySamples();
  TorchRuntimeOptions runtime;
  Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
  t.init_from = base_out / "model.ckpt";
  t.learning_rate = 1e-12;
  t.val_sequence = "00";
  t.val_frames = 2;
  t.out_dir = run_out.path();
  auto validation_median = [&](int seed, int64_t val_seed) {
    t.seed = seed;
    t.val_seed = val_seed;
    const TrainResult r = Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false);
    EXPECT_EQ(r.validation.size(), 1u);
    return r.validation.empty() ? 0.0 : r.validation[0].median_translation_m;
  };
  constexpr double kSameWeights = 1e-6;  // the steps move the weights by ~1e-12
  constexpr double kOtherDraws = 1e-3;   // other perturbations of 2 frames
  EXPECT_NEAR(validation_median(1, 11), validation_median(2, 11), kSameWeights);
  EXPECT_GT(std::abs(validation_median(1, -1) - validation_median(2, -1)), kOtherDraws);
  t.val_seed = -2;
  EXPECT_THROW(Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false),
               std::invalid_argument);
}

TEST(TrainOptions, CosineDecayOfTheLearningRate) {
  TrainOptions t;
  t.dataset = "data";
  t.learning_rate = 1e-3;
  EXPECT_DOUBLE_EQ(t.LearningRateAt(500), 1e-3);  // constant by default
  t.final_learning_rate = 1e-5;
  EXPECT_THROW(t.Check(), std::invalid_argument);  // the decay needs max_steps
  t.max_steps = 1000;
  EXPECT_NO_THROW(t.Check());
  EXPECT_DOUBLE_EQ(t.LearningRateAt(0), 1e-3);
  EXPECT_DOUBLE_EQ(t.LearningRateAt(500), 0.5 * (1e-3 + 1e-5));
  EXPECT_DOUBLE_EQ(t.LearningRateAt(1000), 1e-5);
  EXPECT_DOUBLE_EQ(t.LearningRateAt(2000), 1e-5);
  EXPECT_GT(t.LearningRateAt(250), t.LearningRateAt(251));
  t.final_learning_rate = 2e-3;  // above learning_rate
  EXPECT_THROW(t.Check(), std::invalid_argument);
}

// Adam's update is its learning rate times a term of the gradients alone, so two runs that share
// their first step and batches move in their second step in proportion to its learning rate.
TEST_F(TinySequenceTest, TheDecayedLearningRateIsTheOneTheStepsUse) {
  TrainOptions t = TinyTraining();
  t.learning_rate = 1e-3;
  const PoseNetOptions n = test::TinyPoseNetOptions();
  const SampleOptions s = TinySamples();
  TorchRuntimeOptions runtime;
  auto weights_after = [&](int max_steps, double final_learning_rate) {
    test::TempDir out;
    t.out_dir = out.path();
    t.max_steps = max_steps;
    t.final_learning_rate = final_learning_rate;
    EXPECT_EQ(Train(t, n, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, max_steps);
    PoseNet net(n);
    LoadCheckpoint(out / "model.ckpt", net);
    std::vector<torch::Tensor> flat;
    for (const auto& p : net->parameters()) flat.push_back(p.detach().flatten());
    return torch::cat(flat);
  };
  const torch::Tensor first = weights_after(1, -1.0);
  const torch::Tensor constant = weights_after(2, -1.0);
  const torch::Tensor decayed = weights_after(2, 0.0);  // step 2 at half the rate
  const torch::Tensor to_constant = constant - first, to_decayed = decayed - first;
  ASSERT_GT(to_constant.abs().max().item<double>(), 1e-5);
  const double ratio = (to_decayed * to_constant).sum().item<double>() /
                       (to_constant * to_constant).sum().item<double>();
  constexpr double kRatioTolerance = 1e-3;  // float sums in another order
  EXPECT_NEAR(ratio, 0.5, kRatioTolerance);
}

TEST_F(TinySequenceTest, FineTuningStartsFromAnotherDecodersWeightsWithZeroedHeads) {
  test::TempDir base_out, tuned_out, match_out;
  TrainOptions t = TinyTraining();
  t.out_dir = base_out.path();
  const SampleOptions s = TinySamples();
  TorchRuntimeOptions runtime;
  const PoseNetOptions latent = test::TinyPoseNetOptions();
  Train(t, latent, LHMapNetOptions(), LossOptions(), s, runtime, false);
  PoseNetOptions c2f = latent;
  c2f.flow_decoder = "coarse_to_fine";
  t.out_dir = tuned_out.path();
  t.init_from = base_out / "model.ckpt";
  t.init_zero = {"predict_flow6", "flow_out"};
  t.learning_rate = 1e-12;  // so that the weights stay where they started
  EXPECT_EQ(Train(t, c2f, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, 2);
  PoseNet before(latent), after(c2f);
  LoadCheckpoint(base_out / "model.ckpt", before);
  LoadCheckpoint(tuned_out / "model.ckpt", after);
  const auto a = before->named_parameters(), b = after->named_parameters();
  for (const auto& p : b) {
    const bool zeroed =
        p.key().rfind("predict_flow6.", 0) == 0 || p.key().rfind("flow_out.", 0) == 0;
    const torch::Tensor reference = zeroed ? torch::zeros_like(p.value()) : *a.find(p.key());
    EXPECT_LT((p.value() - reference).abs().max().item<double>(), 1e-9) << p.key();
  }
  // A network with added modules (the match decoder's descriptors) starts from the same weights
  // and trains with its matching losses (log.csv's last two columns: the 1/8 and 1/4 levels).
  PoseNetOptions match = latent;
  match.flow_decoder = "match";
  match.match_displacement = 3;
  match.match_refine_displacement = 2;
  t.out_dir = match_out.path();
  t.init_zero.clear();
  EXPECT_EQ(Train(t, match, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, 2);
  const std::string log = ReadTextFile(match_out / "log.csv");
  EXPECT_EQ(log.substr(0, log.find('\n')),
            "step,epoch,loss,l_t,l_q,flow_epe_px,seconds,match_loss,fine_match_loss,"
            "coarse_match_loss");
  std::vector<double> last = LastLogRow(match_out / "log.csv");
  ASSERT_EQ(last.size(), 10u);
  EXPECT_GT(last[7], 0.0) << log;  // the 1/8 level's matching loss
  EXPECT_GT(last[8], 0.0) << log;  // the 1/4 level's
  EXPECT_EQ(last[9], 0.0) << log;  // no coarse level
  // train_only: a coarse level added to those weights learns alone; every other parameter keeps
  // its value, bit for bit. The same run at a learning rate of ~0 gives the level's initial
  // values (the same seed), from which the trained ones must have moved.
  PoseNetOptions coarse = match;
  coarse.match_coarse_displacement = 2;
  coarse.match_coarse_channels = 8;
  t.init_from = match_out / "model.ckpt";
  t.train_only = {"match_rgb16", "match_depth16"};
  t.learning_rate = 1e-2;
  test::TempDir only_out, still_out;
  t.out_dir = only_out.path();
  EXPECT_EQ(Train(t, coarse, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, 2);
  t.out_dir = still_out.path();
  t.learning_rate = 1e-12;
  EXPECT_EQ(Train(t, coarse, LHMapNetOptions(), LossOptions(), s, runtime, false).steps, 2);
  last = LastLogRow(only_out / "log.csv");
  ASSERT_EQ(last.size(), 10u);
  EXPECT_GT(last[9], 0.0);  // the coarse level's matching loss
  PoseNet matched(match), trained(coarse), still(coarse);
  LoadCheckpoint(match_out / "model.ckpt", matched);
  LoadCheckpoint(only_out / "model.ckpt", trained);
  LoadCheckpoint(still_out / "model.ckpt", still);
  const auto m = matched->named_parameters(), st = still->named_parameters();
  int moved = 0;
  for (const auto& p : trained->named_parameters()) {
    if (const torch::Tensor* v = m.find(p.key())) {
      EXPECT_TRUE(p.value().equal(*v)) << p.key();
    } else {
      ASSERT_TRUE(p.key().rfind("match_rgb16.", 0) == 0 || p.key().rfind("match_depth16.", 0) == 0)
          << p.key();
      moved += (p.value() - *st.find(p.key())).abs().max().item<double>() > 1e-4;
    }
  }
  EXPECT_EQ(moved, 8);  // two convs' weights and biases in each of the two heads
  t.train_only = {"no_such_module"};
  EXPECT_THROW(Train(t, coarse, LHMapNetOptions(), LossOptions(), s, runtime, false),
               std::invalid_argument);
  t.train_only.clear();
  // Bad fine-tune options are named.
  t.init_zero = {"no_such_module"};
  EXPECT_THROW(Train(t, c2f, LHMapNetOptions(), LossOptions(), s, runtime, false),
               std::invalid_argument);
  t.init_zero = {"flow_out"};
  t.init_from = tuned_out / "missing.ckpt";
  EXPECT_THROW(Train(t, c2f, LHMapNetOptions(), LossOptions(), s, runtime, false), FileError);
  t.init_from.clear();
  EXPECT_THROW(Train(t, c2f, LHMapNetOptions(), LossOptions(), s, runtime, false),
               std::invalid_argument);
}

}  // namespace
}  // namespace lhmap::nn
