// lhmap::nn: shapes, the correlation layer against a naive loop, the matching volume and its loss,
// the spatial softmax, the warp, losses at known values, a tiny overfit, checkpoints. One binary:
// each torch process costs ~1 s.
#include "lhmap/nn/pose_net.h"

#include <gtest/gtest.h>
#include <torch/csrc/autograd/profiler_legacy.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <random>
#include <tuple>

#include "lhmap/core/checkpoint_file.h"
#include "lhmap/core/io.h"
#include "lhmap/core/parallel.h"
#include "lhmap/nn/losses.h"
#include "lhmap/nn/runtime.h"
#include "lhmap/nn/tensor_image.h"
#include "lhmap/nn/torch_pose_network.h"
#include "nn_test_util.h"
#include "test_util.h"

namespace lhmap::nn {
namespace {

constexpr double kTol = 1e-5;

PoseNetOptions TestOptions() { return test::TinyPoseNetOptions(); }

class NnTest : public ::testing::Test {
 protected:
  void SetUp() override {
    TorchRuntimeOptions runtime;
    runtime.num_threads = 2;
    ConfigureTorchRuntime(runtime);
    torch::manual_seed(1);
  }
};

void ExpectShapes(const PoseNetOptions& o) {
  PoseNet net(o);
  torch::NoGradGuard no_grad;
  const int64_t h = o.input_height, w = o.input_width;
  const PoseNetOutput out = net->forward(torch::randn({2, 3, h, w}), torch::rand({2, 1, h, w}));
  EXPECT_EQ(out.rotation_wxyz.sizes(), (std::vector<int64_t>{2, 4}));
  EXPECT_EQ(out.translation.sizes(), (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(out.flow_px.sizes(), (std::vector<int64_t>{2, 2, h, w}));
  EXPECT_EQ(out.heat.sizes(), (std::vector<int64_t>{2, 1, h, w}));
  EXPECT_EQ(out.embedding_heat.size(1), o.embedding_channels);
  EXPECT_EQ(out.embedding_heat.size(2), h / 16);
  EXPECT_NEAR(out.rotation_wxyz.norm(2, 1).sub(1).abs().max().item<double>(), 0.0, kTol);
  EXPECT_NEAR(out.heat.sum({2, 3}).sub(1).abs().max().item<double>(), 0.0, 1e-4);
  EXPECT_NEAR(out.w_q.item<double>(), -2.5, 1e-12);
  EXPECT_NEAR(out.w_x.item<double>(), 0.0, 1e-12);
}

TEST_F(NnTest, OutputShapesForBothPresetsAndACustomNetwork) {
  ExpectShapes(TestOptions());
  ExpectShapes(PoseNetOptions::Preset("cpu"));
  ExpectShapes(PoseNetOptions::Preset("paper"));
  EXPECT_THROW(PoseNetOptions::Preset("gpu"), std::invalid_argument);
  PoseNet net(TestOptions());
  EXPECT_THROW(net->forward(torch::zeros({1, 3, 64, 128}), torch::zeros({1, 1, 64, 128})),
               std::invalid_argument);
  PoseNetOptions bad = TestOptions();
  bad.input_width = 100;
  EXPECT_THROW(PoseNet{bad}, std::invalid_argument);
}

PoseNetOptions CoarseToFine(PoseNetOptions o) {
  o.flow_decoder = "coarse_to_fine";
  return o;
}

TEST_F(NnTest, CoarseToFineDecoderHasCoarseFlowsAndItsOwnFingerprint) {
  ExpectShapes(CoarseToFine(TestOptions()));
  ExpectShapes(CoarseToFine(PoseNetOptions::Preset("cpu")));
  const PoseNetOptions o = CoarseToFine(TestOptions());
  PoseNet net(o);
  torch::NoGradGuard no_grad;
  const PoseNetOutput out =
      net->forward(torch::randn({2, 3, 64, 192}), torch::rand({2, 1, 64, 192}));
  ASSERT_EQ(out.coarse_flow_px.size(), 2u);
  EXPECT_EQ(out.coarse_flow_px[0].sizes(), (std::vector<int64_t>{2, 2, 1, 3}));
  EXPECT_EQ(out.coarse_flow_px[1].sizes(), (std::vector<int64_t>{2, 2, 2, 6}));
  PoseNet latent(TestOptions());
  EXPECT_TRUE(latent->forward(torch::randn({1, 3, 64, 192}), torch::rand({1, 1, 64, 192}))
                  .coarse_flow_px.empty());
  // The latent decoder's fingerprint is what checkpoints had before the option existed.
  EXPECT_EQ(TestOptions().Fingerprint().find("decoder"), std::string::npos);
  EXPECT_NE(o.Fingerprint(), TestOptions().Fingerprint());
  PoseNetOptions bad = TestOptions();
  bad.flow_decoder = "pwc";
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

PoseNetOptions Matching(PoseNetOptions o) {
  o.flow_decoder = "match";
  o.match_displacement = 3;
  o.match_channels = 8;
  o.match_refine_displacement = 0;
  return o;
}

TEST_F(NnTest, MatchDecoderHasAMatchingVolumeAndItsOwnFingerprint) {
  ExpectShapes(Matching(TestOptions()));
  ExpectShapes(Matching(PoseNetOptions::Preset("cpu")));
  PoseNet net(Matching(TestOptions()));
  net->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor rgb = torch::randn({2, 3, 64, 192}), depth = torch::rand({2, 1, 64, 192});
  const PoseNetOutput out = net->forward(rgb, depth);
  EXPECT_EQ(out.match_logits.sizes(), (std::vector<int64_t>{2, 49, 8, 24}));
  // The per-pixel flow is the volume's: within the reach of 3 cells of 8 pixels.
  EXPECT_LE(out.flow_px.abs().max().item<double>(), 3 * 8 + kTol);
  const PoseNetOutput again = net->ForwardEncoded(net->EncodeImage(rgb), depth);
  EXPECT_TRUE(out.flow_px.equal(again.flow_px));
  EXPECT_TRUE(out.heat.equal(again.heat));
  EXPECT_FALSE(PoseNet(TestOptions())->forward(rgb, depth).match_logits.defined());
  const std::string f = Matching(TestOptions()).Fingerprint();
  EXPECT_NE(f.find("decoder match r 3 mc 8"), std::string::npos) << f;
  PoseNetOptions bad = Matching(TestOptions());
  bad.match_displacement = 0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

// A matching task for the tiny network: smooth random blobs (a 16x48 noise upsampled, so that a
// cell's neighbourhood is distinctive) as the image, and its first channel moved `shift_px` to
// the left as the depth: every depth pixel's match lies `shift_px` to the right.
struct ShiftedPair {
  torch::Tensor rgb, depth, flow_gt, mask;
};
ShiftedPair MakeShiftedPair(int64_t shift_px) {
  ShiftedPair p;
  p.rgb = torch::nn::functional::interpolate(torch::randn({2, 3, 16, 48}),
                                             torch::nn::functional::InterpolateFuncOptions()
                                                 .size(std::vector<int64_t>{64, 192})
                                                 .mode(torch::kBilinear)
                                                 .align_corners(false));
  p.depth = torch::roll(p.rgb.slice(1, 0, 1), {-shift_px}, {3}).abs() * 0.2 + 0.05;
  p.flow_gt = torch::zeros({2, 2, 64, 192});
  p.flow_gt.select(1, 0).fill_(static_cast<double>(shift_px));
  p.mask = torch::ones({2, 1, 64, 192});
  return p;
}

PoseNetOptions Refining(PoseNetOptions o) {
  o = Matching(o);
  o.match_refine_displacement = 2;
  o.match_refine_channels = 8;
  return o;
}

TEST_F(NnTest, MatchDecoderFineLevelRefinesTheCoarseFlowWithinItsReach) {
  ExpectShapes(Refining(TestOptions()));
  PoseNet net(Refining(TestOptions()));
  net->eval();
  torch::NoGradGuard no_grad;
  const torch::Tensor rgb = torch::randn({2, 3, 64, 192}), depth = torch::rand({2, 1, 64, 192});
  const PoseNetOutput out = net->forward(rgb, depth);
  EXPECT_EQ(out.match_logits.sizes(), (std::vector<int64_t>{2, 49, 8, 24}));
  EXPECT_EQ(out.fine_match_logits.sizes(), (std::vector<int64_t>{2, 25, 16, 48}));
  EXPECT_EQ(out.fine_base_px.sizes(), (std::vector<int64_t>{2, 2, 16, 48}));
  // The base is the coarse reach (3 cells of 8 px) at most, the flow that plus 2 cells of 4 px.
  EXPECT_LE(out.fine_base_px.abs().max().item<double>(), 3 * 8 + kTol);
  EXPECT_LE(out.flow_px.abs().max().item<double>(), 3 * 8 + 2 * 4 + kTol);
  const PoseNetOutput again = net->ForwardEncoded(net->EncodeImage(rgb), depth);
  EXPECT_TRUE(out.flow_px.equal(again.flow_px));
  EXPECT_TRUE(out.heat.equal(again.heat));
  // Without the flow only the pose is computed, and it is the same.
  const PoseNetOutput pose_only = net->ForwardEncoded(net->EncodeImage(rgb), depth, {false});
  EXPECT_TRUE(out.translation.equal(pose_only.translation));
  EXPECT_TRUE(out.rotation_wxyz.equal(pose_only.rotation_wxyz));
  EXPECT_FALSE(pose_only.flow_px.defined() || pose_only.heat.defined() ||
               pose_only.match_logits.defined() || pose_only.fine_match_logits.defined());
  // Without the fine level there are no fine outputs, and the fingerprints differ (checkpoints
  // written before the option keep theirs).
  EXPECT_FALSE(PoseNet(Matching(TestOptions()))->forward(rgb, depth).fine_match_logits.defined());
  // A request without the fine level gives the 1/8 level's flow and heat: those of the same
  // weights in a network that has no fine level.
  PoseNet plain(Matching(TestOptions()));
  const auto refining_parameters = net->named_parameters();
  for (auto& p : plain->named_parameters()) p.value().copy_(*refining_parameters.find(p.key()));
  plain->eval();
  FlowRequest unrefined;
  unrefined.fine_level = false;
  const PoseNetOutput u = net->ForwardEncoded(net->EncodeImage(rgb), depth, unrefined);
  const PoseNetOutput m = plain->forward(rgb, depth);
  EXPECT_FALSE(u.fine_match_logits.defined());
  EXPECT_TRUE(u.flow_px.equal(m.flow_px));
  EXPECT_TRUE(u.heat.equal(m.heat));
  EXPECT_TRUE(u.translation.equal(out.translation));
  EXPECT_GT((u.flow_px - out.flow_px).abs().max().item<double>(), 1e-3);
  EXPECT_EQ(Matching(TestOptions()).Fingerprint().find("refine"), std::string::npos);
  const std::string f = Refining(TestOptions()).Fingerprint();
  EXPECT_NE(f.find("decoder match r 3 mc 8 refine r 2 mc 8"), std::string::npos) << f;
  PoseNetOptions bad = Refining(TestOptions());
  bad.match_refine_displacement = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

PoseNetOptions WithCoarseLevel(PoseNetOptions o, int r16 = 2) {
  o = Refining(o);
  o.match_coarse_displacement = r16;
  o.match_coarse_channels = 8;
  return o;
}

TEST_F(NnTest, MatchDecoderCoarseLevelLeavesTheDefaultFlowAndStartsTheFlowThatAsksForIt) {
  ExpectShapes(WithCoarseLevel(TestOptions()));
  PoseNet plain(Refining(TestOptions())), coarse(WithCoarseLevel(TestOptions()));
  torch::NoGradGuard no_grad;
  // The coarse network with the plain one's weights in the modules both have.
  const auto plain_parameters = plain->named_parameters();
  for (auto& p : coarse->named_parameters()) {
    if (const torch::Tensor* v = plain_parameters.find(p.key())) p.value().copy_(*v);
  }
  plain->eval();
  coarse->eval();
  const torch::Tensor rgb = torch::randn({2, 3, 64, 192}), depth = torch::rand({2, 1, 64, 192});
  const PoseNetOutput a = plain->forward(rgb, depth), b = coarse->forward(rgb, depth);
  EXPECT_FALSE(a.coarse_match_logits.defined());
  EXPECT_EQ(b.coarse_match_logits.sizes(), (std::vector<int64_t>{2, 25, 4, 12}));
  // The default request does not use the coarse level: the same flow, heat and pose.
  EXPECT_TRUE(a.flow_px.equal(b.flow_px));
  EXPECT_TRUE(a.heat.equal(b.heat));
  EXPECT_TRUE(a.match_logits.equal(b.match_logits));
  EXPECT_TRUE(a.translation.equal(b.translation));
  // from_coarse: the 1/8 level matches around the coarse flow, so the flow reaches 2 cells of 16
  // px, plus 3 of 8 px, plus the fine level's 2 of 4 px.
  FlowRequest from_coarse;
  from_coarse.from_coarse = true;
  const PoseNetOutput c = coarse->ForwardEncoded(coarse->EncodeImage(rgb), depth, from_coarse);
  EXPECT_TRUE(c.translation.equal(b.translation));
  // Another matching centre gives another flow: by more than rounding (kFlowDiffers), on any BLAS.
  constexpr double kFlowDiffers = 1e-2;  // px
  EXPECT_GT((c.flow_px - b.flow_px).abs().max().item<double>(), kFlowDiffers);
  EXPECT_LE(c.flow_px.abs().max().item<double>(), 2 * 16 + 3 * 8 + 2 * 4 + kTol);
  EXPECT_NEAR(c.heat.sum({2, 3}).sub(1).abs().max().item<double>(), 0.0, 1e-4);
  EXPECT_THROW(plain->ForwardEncoded(plain->EncodeImage(rgb), depth, from_coarse),
               std::invalid_argument);
  PoseNet latent(TestOptions());
  EXPECT_THROW(latent->ForwardEncoded(latent->EncodeImage(rgb), depth, from_coarse),
               std::invalid_argument);
  // A request's 1/8 reach replaces the options' for that call; the options' own gives the default.
  FlowRequest wider;
  wider.match_displacement = 5;
  const PoseNetOutput d = plain->ForwardEncoded(plain->EncodeImage(rgb), depth, wider);
  EXPECT_EQ(d.match_logits.size(1), 121);
  EXPECT_LE(d.flow_px.abs().max().item<double>(), 5 * 8 + 2 * 4 + kTol);
  EXPECT_GT((d.flow_px - a.flow_px).abs().max().item<double>(), kFlowDiffers);
  FlowRequest same;
  same.match_displacement = 3;
  EXPECT_TRUE(plain->ForwardEncoded(plain->EncodeImage(rgb), depth, same).flow_px.equal(a.flow_px));
  // The fingerprints differ; one without the level keeps what checkpoints had before it.
  EXPECT_EQ(Refining(TestOptions()).Fingerprint().find("coarse"), std::string::npos);
  const std::string f = WithCoarseLevel(TestOptions()).Fingerprint();
  EXPECT_NE(f.find("refine r 2 mc 8 coarse r 2 mc 8"), std::string::npos) << f;
  PoseNetOptions bad = WithCoarseLevel(TestOptions());
  bad.match_coarse_displacement = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

TEST_F(NnTest, MatchDecoderCoarseLevelReachesShiftsBeyondTheEighthLevel) {
  // Two matching tasks: the depth moved 12 px (within the 1/8 level's reach of 3 cells of 8 px)
  // and 40 px (beyond it and the fine level's 8 px, within the coarse level's 3 cells of 16 px).
  // Trained with the three matching losses, as `lhmap train` does, the flow that starts at the
  // coarse level finds the long shift; the default flow cannot reach it.
  PoseNet net(WithCoarseLevel(TestOptions(), 3));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  const ShiftedPair pairs[] = {MakeShiftedPair(12), MakeShiftedPair(40)};
  for (int step = 0; step < 200; ++step) {
    const ShiftedPair& p = pairs[step % 2];
    adam.zero_grad();
    const PoseNetOutput out = net->forward(p.rgb, p.depth);
    (MatchLoss(out.match_logits, p.flow_gt, p.mask, 3) +
     MatchLoss(out.fine_match_logits, p.flow_gt, p.mask, 2, out.fine_base_px) +
     MatchLoss(out.coarse_match_logits, p.flow_gt, p.mask, 3))
        .backward();
    adam.step();
  }
  net->eval();
  torch::NoGradGuard no_grad;
  const ShiftedPair& p = pairs[1];
  FlowRequest from_coarse;
  from_coarse.from_coarse = true;
  const auto features = net->EncodeImage(p.rgb);
  const double coarse_x = net->ForwardEncoded(features, p.depth, from_coarse)
                              .flow_px.select(1, 0)
                              .median()
                              .item<double>();
  const double default_x =
      net->forward(p.rgb, p.depth).flow_px.select(1, 0).median().item<double>();
  EXPECT_NEAR(coarse_x, 40.0, 6.0) << "default flow: " << default_x;
  EXPECT_LT(default_x, 3 * 8 + 2 * 4 + kTol);
}

TEST_F(NnTest, MatchLossWithABaseFlowScoresTheResidual) {
  const int md = 2;
  torch::manual_seed(5);
  const torch::Tensor logits = torch::randn({2, 25, 4, 6});
  const torch::Tensor flow = torch::rand({2, 2, 16, 24}) * 12.0 - 6.0;
  const torch::Tensor mask = (torch::rand({2, 1, 16, 24}) > 0.3).to(torch::kFloat);
  // A base of (4, -4) px everywhere: the loss is that of the flow minus the base.
  torch::Tensor base = torch::zeros({2, 2, 4, 6});
  base.select(1, 0).fill_(4.0);
  base.select(1, 1).fill_(-4.0);
  torch::Tensor base_full = torch::zeros_like(flow);
  base_full.select(1, 0).fill_(4.0);
  base_full.select(1, 1).fill_(-4.0);
  const double with_base = MatchLoss(logits, flow, mask, md, base).item<double>();
  EXPECT_GT(with_base, 0.0);
  EXPECT_NEAR(with_base, MatchLoss(logits, flow - base_full, mask, md).item<double>(), kTol);
  EXPECT_GT(std::abs(with_base - MatchLoss(logits, flow, mask, md).item<double>()), kTol);
  EXPECT_THROW(MatchLoss(logits, flow, mask, md, torch::zeros({2, 2, 4, 5})),
               std::invalid_argument);
}

TEST_F(NnTest, MatchDecoderFineLevelLearnsFromItsLoss) {
  // The depth is the image's first channel moved 12 pixels (1.5 coarse cells, 3 fine cells) to
  // the left. Trained with both matching losses, as `lhmap train` does, the fine level's loss
  // (over the cells whose residual lies within its reach) must fall. It starts to once the
  // coarse level has learnt the shift (~60 steps here): 3.15 -> 2.58 in 150 steps (log 25 =
  // 3.22 is a flat volume).
  PoseNet net(Refining(TestOptions()));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  const ShiftedPair p = MakeShiftedPair(12);
  auto losses = [&] {
    const PoseNetOutput out = net->forward(p.rgb, p.depth);
    return std::make_pair(MatchLoss(out.match_logits, p.flow_gt, p.mask, 3),
                          MatchLoss(out.fine_match_logits, p.flow_gt, p.mask, 2, out.fine_base_px));
  };
  const double first = losses().second.item<double>();
  EXPECT_GT(first, 0.0);
  for (int step = 0; step < 150; ++step) {
    adam.zero_grad();
    const auto [coarse, fine] = losses();
    (coarse + fine).backward();
    adam.step();
  }
  const double last = losses().second.item<double>();
  EXPECT_LT(last, 0.9 * first) << first << " -> " << last;
}

TEST_F(NnTest, MatchLogitsPeakAtAKnownShift) {
  const int md = 2, k = 2 * md + 1, dy = 1, dx = -2;
  const torch::Tensor f2 = torch::randn({1, 8, 6, 7});
  // f1[y, x] = f2[y + dy, x + dx]: every cell's match is (dx, dy) away.
  const torch::Tensor f1 = torch::roll(f2, {-dy, -dx}, {2, 3});
  const torch::Tensor logits = MatchLogits(f1, f2, md);
  ASSERT_EQ(logits.sizes(), (std::vector<int64_t>{1, k * k, 6, 7}));
  const int64_t expected = (dy + md) * k + (dx + md);
  for (int y = 0; y + dy < 6; ++y) {
    for (int x = -dx; x < 7; ++x) {
      EXPECT_EQ(logits[0].select(1, y).select(1, x).argmax().item<int64_t>(), expected);
      EXPECT_NEAR(logits[0][expected][y][x].item<double>(), 1.0 / kMatchTemperature, 1e-4);
    }
  }
  // Candidates outside the image can never win: exactly those whose shifted product with a map
  // of ones is zero.
  EXPECT_LT(logits[0][0][0][0].item<double>(), -1e3);
  const torch::Tensor ones = torch::ones({1, 1, 6, 7});
  EXPECT_TRUE(torch::equal(logits.lt(-1e3), CostVolume(ones, ones, md).lt(0.5)));
}

TEST_F(NnTest, SoftArgmaxFlowReadsSubCellDisplacements) {
  const int md = 3, k = 2 * md + 1;
  torch::Tensor logits = torch::full({1, k * k, 1, 2}, -1e4);
  // Cell 0: two equal candidates at (dx, dy) = (2, 1) and (3, 1); cell 1: one at (-3, 0).
  logits[0][(1 + md) * k + (2 + md)][0][0] = 5.0;
  logits[0][(1 + md) * k + (3 + md)][0][0] = 5.0;
  logits[0][(0 + md) * k + (-3 + md)][0][1] = 5.0;
  const auto [flow, confidence] = SoftArgmaxFlow(logits, md);
  EXPECT_NEAR(flow[0][0][0][0].item<double>(), 2.5, kTol);
  EXPECT_NEAR(flow[0][1][0][0].item<double>(), 1.0, kTol);
  EXPECT_NEAR(flow[0][0][0][1].item<double>(), -3.0, kTol);
  EXPECT_NEAR(flow[0][1][0][1].item<double>(), 0.0, kTol);
  EXPECT_NEAR(confidence.min().item<double>(), 1.0, kTol);
  // A flat volume has little probability near its argmax.
  const auto flat = SoftArgmaxFlow(torch::zeros({1, k * k, 1, 1}), md);
  EXPECT_LT(flat.second.item<double>(), 9.0 / (k * k) + kTol);
  EXPECT_THROW(SoftArgmaxFlow(torch::zeros({1, 5, 1, 1}), md), std::invalid_argument);
}

TEST_F(NnTest, MatchLossIsTheCrossEntropyOfTheSplitTargetWithinReach) {
  const int md = 2, k = 2 * md + 1, factor = 4;
  // A 1x4 grid of cells; every pixel's target is 1.5 cells right: cells 0 and 1 can reach it,
  // cells 2 and 3 would land outside the grid.
  const torch::Tensor flow = torch::zeros({1, 2, factor, 4 * factor});
  flow.select(1, 0).fill_(1.5 * factor);
  const torch::Tensor mask = torch::ones({1, 1, factor, 4 * factor});
  torch::Tensor logits = torch::zeros({1, k * k, 1, 4});  // flat: cross-entropy log(k^2)
  for (int x = 0; x < 2; ++x) {
    logits.select(3, x).fill_(-1e4);
    logits[0][md * k + 1 + md][0][x] = 0.0;  // (dx, dy) = (1, 0)
    logits[0][md * k + 2 + md][0][x] = 0.0;  // (2, 0)
  }
  // The target splits half and half between (1, 0) and (2, 0): the loss is log 2 at the two
  // cells that can reach it, and the two that cannot are left out.
  EXPECT_NEAR(MatchLoss(logits, flow, mask, md).item<double>(), std::log(2.0), kTol);
  const torch::Tensor flat = torch::zeros({1, k * k, 1, 4});
  EXPECT_NEAR(MatchLoss(flat, flow, mask, md).item<double>(), std::log(k * k), kTol);
  // Beyond the reach, or without a target, nothing is left: 0.
  EXPECT_EQ(MatchLoss(flat, flow * 3.0, mask, md).item<double>(), 0.0);
  EXPECT_EQ(MatchLoss(flat, flow, torch::zeros_like(mask), md).item<double>(), 0.0);
  EXPECT_THROW(MatchLoss(torch::zeros({1, 3, 1, 4}), flow, mask, md), std::invalid_argument);
}

TEST_F(NnTest, MatchDecoderLearnsToMatchTheImageWithTheDepth) {
  // The depth is the image's first channel moved 8 pixels (one cell) to the left: every depth
  // cell's match lies one cell to the right. The matching loss must fall.
  PoseNet net(Matching(TestOptions()));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  const ShiftedPair p = MakeShiftedPair(8);
  auto loss = [&] {
    return MatchLoss(net->forward(p.rgb, p.depth).match_logits, p.flow_gt, p.mask, 3);
  };
  const double first = loss().item<double>();
  for (int step = 0; step < 60; ++step) {
    adam.zero_grad();
    loss().backward();
    adam.step();
  }
  const double last = loss().item<double>();
  EXPECT_LT(last, 0.5 * first) << first << " -> " << last;
}

TEST_F(NnTest, PooledFlowTargetIsTheMaskedMeanOfEachBlock) {
  torch::Tensor flow = torch::zeros({1, 2, 4, 4}), mask = torch::zeros({1, 1, 4, 4});
  // Block (0, 0): two targets; block (0, 1): one; blocks (1, *): none.
  flow[0][0][0][0] = 2.0;
  flow[0][1][0][0] = -4.0;
  flow[0][0][1][1] = 6.0;
  mask[0][0][0][0] = 1.0;
  mask[0][0][1][1] = 1.0;
  flow[0][0][0][3] = 5.0;
  mask[0][0][0][3] = 1.0;
  flow[0][0][3][3] = 100.0;  // no mask: ignored
  const auto [target, level_mask] = PoolFlowTarget(flow, mask, 2);
  EXPECT_NEAR(target[0][0][0][0].item<double>(), 4.0, kTol);
  EXPECT_NEAR(target[0][1][0][0].item<double>(), -2.0, kTol);
  EXPECT_NEAR(target[0][0][0][1].item<double>(), 5.0, kTol);
  EXPECT_EQ(level_mask.sum().item<double>(), 2.0);
  EXPECT_EQ(level_mask[0][0][1][1].item<double>(), 0.0);
  // The coarse error of a prediction equal to the pooled target is 0, and 3 px off is 3 px.
  EXPECT_NEAR(CoarseFlowEpe({target}, flow, mask).item<double>(), 0.0, kTol);
  torch::Tensor off = target.clone();
  off.select(1, 0).add_(3.0);
  EXPECT_NEAR(CoarseFlowEpe({off, target}, flow, mask).item<double>(), 3.0, kTol);
  EXPECT_NEAR(CoarseFlowEpe({}, flow, mask).item<double>(), 0.0, kTol);
}

TEST_F(NnTest, CoarseFlowsLearnFromTheirLoss) {
  PoseNet net(CoarseToFine(TestOptions()));
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(3e-3));
  const torch::Tensor rgb = torch::randn({1, 3, 64, 192}), depth = torch::rand({1, 1, 64, 192});
  const torch::Tensor flow_gt = torch::full({1, 2, 64, 192}, 12.0);
  const torch::Tensor mask = (depth > 0.5).to(torch::kFloat);
  auto errors = [&] {
    const PoseNetOutput out = net->forward(rgb, depth);
    return std::make_pair(CoarseFlowEpe(out.coarse_flow_px, flow_gt, mask),
                          MaskedFlowEpe(out.flow_px, flow_gt, mask));
  };
  const auto [coarse_first, fine_first] = errors();
  for (int step = 0; step < 25; ++step) {
    adam.zero_grad();
    const auto [coarse, fine] = errors();
    (coarse + fine).backward();
    adam.step();
  }
  // Both the coarse flows (through their own loss) and the per-pixel flow learn.
  const auto [coarse_last, fine_last] = errors();
  EXPECT_LT(coarse_last.item<double>(), 0.5 * coarse_first.item<double>());
  EXPECT_LT(fine_last.item<double>(), 0.5 * fine_first.item<double>());
}

TEST_F(NnTest, EncodedImageGivesTheSameOutputsAsForward) {
  // The localizer encodes the image once per frame and reuses the pyramid in every pass.
  PoseNet net(TestOptions());
  net->eval();
  const auto& o = net->options();
  torch::manual_seed(3);
  const torch::Tensor rgb = torch::randn({1, 3, o.input_height, o.input_width});
  const torch::Tensor depth = torch::rand({1, 1, o.input_height, o.input_width});
  const torch::Tensor other_depth = torch::rand({1, 1, o.input_height, o.input_width});
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> features = net->EncodeImage(rgb);
  for (const torch::Tensor& d : {depth, other_depth}) {
    const PoseNetOutput a = net->forward(rgb, d), b = net->ForwardEncoded(features, d);
    EXPECT_TRUE(a.translation.equal(b.translation));
    EXPECT_TRUE(a.rotation_wxyz.equal(b.rotation_wxyz));
    EXPECT_TRUE(a.flow_px.equal(b.flow_px));
    EXPECT_TRUE(a.heat.equal(b.heat));
  }
  EXPECT_THROW(net->ForwardEncoded({}, depth), std::invalid_argument);
  EXPECT_THROW(net->ForwardEncoded(features, torch::zeros({1, 1, 64, 128})), std::invalid_argument);
}

// The localizer appends the image's matching descriptors to the pyramid once per frame
// (AppendImageDescriptors); every request must give what it gives without them, and
// coarse_logits false must leave the coarse logits out unless from_coarse needs them.
TEST_F(NnTest, AppendedImageDescriptorsGiveTheSameOutputs) {
  PoseNet net(WithCoarseLevel(TestOptions()));
  net->eval();
  torch::manual_seed(6);
  const torch::Tensor rgb = torch::randn({1, 3, 64, 192}), depth = torch::rand({1, 1, 64, 192});
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> levels = net->EncodeImage(rgb);
  std::vector<torch::Tensor> with = levels;
  net->AppendImageDescriptors(&with);
  ASSERT_EQ(with.size(), levels.size() + 3);
  net->AppendImageDescriptors(&with);  // already there: nothing added
  EXPECT_EQ(with.size(), levels.size() + 3);
  auto expect_same = [](const torch::Tensor& a, const torch::Tensor& b, const char* what,
                        int request) {
    ASSERT_EQ(a.defined(), b.defined()) << what << ", request " << request;
    if (a.defined()) {
      EXPECT_TRUE(a.equal(b)) << what << ", request " << request;
    }
  };
  std::vector<FlowRequest> requests(4);
  requests[1].from_coarse = true;
  requests[2].fine_level = false;
  requests[3].from_coarse = true;
  requests[3].input_size = false;
  for (size_t k = 0; k < requests.size(); ++k) {
    for (const bool coarse_logits : {true, false}) {
      FlowRequest request = requests[k];
      request.coarse_logits = coarse_logits;
      const int id = static_cast<int>(2 * k + (coarse_logits ? 0 : 1));
      const PoseNetOutput a = net->ForwardEncoded(levels, depth, requests[k]);
      const PoseNetOutput b = net->ForwardEncoded(with, depth, request);
      expect_same(a.translation, b.translation, "translation", id);
      expect_same(a.rotation_wxyz, b.rotation_wxyz, "rotation", id);
      expect_same(a.flow_px, b.flow_px, "flow", id);
      expect_same(a.heat, b.heat, "heat", id);
      expect_same(a.grid_flow_px, b.grid_flow_px, "grid flow", id);
      expect_same(a.grid_confidence, b.grid_confidence, "grid confidence", id);
      expect_same(a.match_logits, b.match_logits, "1/8 logits", id);
      expect_same(a.fine_match_logits, b.fine_match_logits, "1/4 logits", id);
      ASSERT_TRUE(a.coarse_match_logits.defined());
      if (coarse_logits || request.from_coarse) {
        expect_same(a.coarse_match_logits, b.coarse_match_logits, "1/16 logits", id);
      } else {
        EXPECT_FALSE(b.coarse_match_logits.defined()) << id;
      }
    }
  }
  // Other decoders have no matching descriptors.
  PoseNet latent(TestOptions());
  std::vector<torch::Tensor> latent_levels = latent->EncodeImage(rgb);
  latent->AppendImageDescriptors(&latent_levels);
  EXPECT_EQ(latent_levels.size(), levels.size());
}

// TorchPoseNetwork (the localizer's network) resizes the match decoder's flow and heat from its
// grid with OpenCV (FlowRequest::input_size false); it gives what the network's own forward gives
// at the input size, for the match decoder with and without its fine level and for the latent one
// (which resizes in LibTorch). The grid outputs are what the input-size ones are resized from.
TEST_F(NnTest, TorchPoseNetworkGivesTheForwardsFlowAndHeat) {
  constexpr double kFlowTolPx = 1e-4;   // float rounding of the two resizes
  constexpr double kHeatRelTol = 1e-5;  // of the heat's largest value
  test::TempDir dir;
  for (const auto& [decoder, refine] :
       {std::pair<std::string, int>{"match", 2}, {"match", 0}, {"latent", 0}}) {
    PoseNetOptions o = TestOptions();
    o.flow_decoder = decoder;
    o.match_refine_displacement = refine;
    torch::manual_seed(5);
    PoseNet net(o);
    net->eval();
    const std::string ckpt = dir / (decoder + std::to_string(refine) + ".ckpt");
    SaveCheckpoint(ckpt, net, 0);
    cv::Mat image(o.input_height, o.input_width, CV_32FC3),
        depth(o.input_height, o.input_width, CV_32F, cv::Scalar(0.0f));
    cv::randn(image, 0.0, 1.0);
    std::mt19937 rng(2);
    std::uniform_real_distribution<float> unit(0.0f, 1.0f);
    for (int k = 0; k < 800; ++k) {
      depth.at<float>(static_cast<int>(unit(rng) * (o.input_height - 1)),
                      static_cast<int>(unit(rng) * (o.input_width - 1))) = 0.05f + unit(rng) * 0.3f;
    }
    std::unique_ptr<PoseNetwork> network = TorchPoseNetworks(o, TorchRuntimeOptions()).load(ckpt);
    network->SetImage(image);
    const PoseNetworkOutput got = network->Run(depth, PoseQuery());
    torch::NoGradGuard no_grad;
    const torch::Tensor rgb = ImageToChw(image).unsqueeze(0), d = ImageToChw(depth).unsqueeze(0);
    const PoseNetOutput want = net->forward(rgb, d);
    auto plane = [](const torch::Tensor& t) {
      return cv::Mat(static_cast<int>(t.size(0)), static_cast<int>(t.size(1)), CV_32F,
                     t.contiguous().data_ptr<float>())
          .clone();
    };
    EXPECT_LE(cv::norm(got.flow_x_px, plane(want.flow_px[0][0]), cv::NORM_INF), kFlowTolPx)
        << decoder << " " << refine;
    EXPECT_LE(cv::norm(got.flow_y_px, plane(want.flow_px[0][1]), cv::NORM_INF), kFlowTolPx)
        << decoder << " " << refine;
    const cv::Mat want_heat = plane(want.heat[0][0]);
    double heat_max = 0.0;
    cv::minMaxLoc(want_heat, nullptr, &heat_max);
    EXPECT_LE(cv::norm(got.heat, want_heat, cv::NORM_INF), kHeatRelTol * heat_max)
        << decoder << " " << refine;
    EXPECT_TRUE(got.correction.translation.isApprox(PredictedCorrection(want, 0).translation));
    if (decoder == "match") {
      FlowRequest grid;
      grid.input_size = false;
      const PoseNetOutput g = net->forward(rgb, d),
                          at_grid = net->ForwardEncoded(net->EncodeImage(rgb), d, grid);
      EXPECT_FALSE(at_grid.flow_px.defined());
      EXPECT_EQ(at_grid.grid_flow_px.size(2), o.input_height / (refine > 0 ? 4 : 8));
      EXPECT_TRUE(at_grid.translation.equal(g.translation));
      // PoseQuery::fine_level false reaches the network: the 1/8 level's flow.
      PoseQuery unrefined;
      unrefined.fine_level = false;
      FlowRequest eighth;
      eighth.fine_level = false;
      const PoseNetOutput want8 = net->ForwardEncoded(net->EncodeImage(rgb), d, eighth);
      EXPECT_LE(cv::norm(network->Run(depth, unrefined).flow_x_px, plane(want8.flow_px[0][0]),
                         cv::NORM_INF),
                kFlowTolPx)
          << refine;
    } else {
      FlowRequest grid;
      grid.input_size = false;
      EXPECT_THROW(net->ForwardEncoded(net->EncodeImage(rgb), d, grid), std::invalid_argument);
    }
  }
}

// Without autograd the convolutions go straight to oneDNN (ConvForward in pose_net.cc), with it
// through LibTorch's dispatch, which takes its im2col path on small maps: at the cpu preset's
// size (its 1/32 and 1/64 maps are 6 x 20 and 3 x 10 cells) the image pyramid and the pose
// (through the dense blocks and the heat's convolutions) agree to float rounding.
TEST_F(NnTest, InferenceConvolutionsGiveTheNumbersOfTheTrainingPath) {
  constexpr double kFeatureTol = 1e-4;  // of features of order 1, after ~20 layers
  constexpr double kPoseTol = 1e-4;
  PoseNet net(PoseNetOptions::Preset("cpu"));
  net->eval();
  const auto& o = net->options();
  torch::manual_seed(4);
  const torch::Tensor rgb = torch::randn({1, 3, o.input_height, o.input_width});
  const torch::Tensor depth = torch::rand({1, 1, o.input_height, o.input_width});
  std::vector<torch::Tensor> trained_path;
  PoseNetOutput trained_pose;
  {
    torch::AutoGradMode grad(true);
    trained_path = net->EncodeImage(rgb);
    ASSERT_TRUE(trained_path.back().requires_grad());
    trained_pose = net->ForwardEncoded(trained_path, depth, {false});
  }
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> inference = net->EncodeImage(rgb);
  ASSERT_EQ(inference.size(), trained_path.size());
  for (size_t l = 0; l < inference.size(); ++l) {
    EXPECT_NEAR((inference[l] - trained_path[l]).abs().max().item<double>(), 0.0, kFeatureTol)
        << "level " << l + 1;
  }
  const PoseNetOutput pose = net->ForwardEncoded(inference, depth, {false});
  EXPECT_NEAR((pose.translation - trained_pose.translation).abs().max().item<double>(), 0.0,
              kPoseTol);
  EXPECT_NEAR((pose.rotation_wxyz - trained_pose.rotation_wxyz).abs().max().item<double>(), 0.0,
              kPoseTol);
  // Which operators run, as LibTorch's profiler records them: oneDNN's directly, or aten::conv2d
  // (which the profiler counts the work of) inside a DispatchedConvolutions scope. The pyramid
  // has 19 convolutions (the stem and 3 per level).
  namespace prof = torch::autograd::profiler;
  auto count_ops = [&](const char* name) {
    prof::enableProfilerLegacy(torch::profiler::impl::ProfilerConfig(
        torch::profiler::impl::ProfilerState::CPU, false, false));
    net->EncodeImage(rgb);
    int n = 0;
    for (auto& list : prof::disableProfilerLegacy()) {
      for (auto& event : list) {
        n += event.kind() == prof::EventKind::PushRange && std::string(event.name()) == name;
      }
    }
    return n;
  };
  EXPECT_EQ(count_ops("aten::conv2d"), 0);
  EXPECT_EQ(count_ops("aten::mkldnn_convolution"), 19);
  {
    const DispatchedConvolutions dispatched;
    EXPECT_EQ(count_ops("aten::conv2d"), 19);
  }
  EXPECT_EQ(count_ops("aten::conv2d"), 0);
  // Inference keeps each convolution's weights reordered for oneDNN; weights changed in place
  // (as an optimizer step does), given other storage (as loading a checkpoint does) or replaced
  // by another tensor are seen.
  for (const int change : {0, 1, 2}) {
    for (auto& p : net->parameters()) {
      if (p.dim() != 4) continue;
      if (change == 0) p.mul_(0.5);
      if (change == 1) p.set_(p.clone() * 1.5);
    }
    if (change == 2) {
      for (auto& module : net->modules(/*include_self=*/false)) {
        if (auto conv = std::dynamic_pointer_cast<torch::nn::Conv2dImpl>(module)) {
          conv->weight = conv->weight.clone() * 0.8;
        }
      }
    }
    const std::vector<torch::Tensor> changed = net->EncodeImage(rgb);
    std::vector<torch::Tensor> reference;
    {
      const DispatchedConvolutions dispatched;
      reference = net->EncodeImage(rgb);
    }
    for (size_t l = 0; l < changed.size(); ++l) {
      const double scale = reference[l].abs().max().item<double>();
      EXPECT_NEAR((changed[l] - reference[l]).abs().max().item<double>(), 0.0,
                  kFeatureTol * std::max(1.0, scale))
          << "level " << l + 1 << ", change " << change;
    }
  }
}

TEST_F(NnTest, InferenceKernelsGiveTheNumbersOfTheAutogradPath) {
  // Without a gradient wanted, CostVolume and SoftArgmaxFlow run fused CPU loops; with one, the
  // LibTorch expressions that training differentiates. Both must agree: the small volume
  // (unfolded) and the large one (shift by shift), with an even and an odd channel count (the
  // kernel sums two channels per sweep), a reach beyond the map's width and height, and the
  // soft-argmax.
  constexpr double kKernelTol = 1e-5;
  for (const auto& [md, size, channels] : {std::make_tuple(2, 6, 8), std::make_tuple(6, 24, 8),
                                           std::make_tuple(3, 9, 7), std::make_tuple(9, 3, 3)}) {
    const torch::Tensor f1 = torch::randn({2, channels, size, size + 5}, torch::requires_grad());
    const torch::Tensor f2 = torch::randn({2, channels, size, size + 5}, torch::requires_grad());
    const torch::Tensor with_grad = CostVolume(f1, f2, md);
    ASSERT_TRUE(with_grad.requires_grad());
    torch::NoGradGuard no_grad;
    const torch::Tensor fused = CostVolume(f1, f2, md);
    ASSERT_FALSE(fused.requires_grad());
    EXPECT_EQ(fused.sizes(), with_grad.sizes());
    EXPECT_NEAR((fused - with_grad).abs().max().item<double>(), 0.0, kKernelTol) << md;
    // MatchLogits: cosines over the temperature, -1e4 outside the image, with a cell whose
    // features are all zero (F::normalize's eps) in each map.
    torch::Tensor g1 = f1.detach().clone(), g2 = f2.detach().clone();
    g1.select(0, 1).select(1, 2).select(1, 3).zero_();
    g2.select(0, 0).select(1, 1).select(1, 1).zero_();
    torch::Tensor logits_grad;
    {
      torch::AutoGradMode grad(true);
      logits_grad = MatchLogits(g1.requires_grad_(true), g2.requires_grad_(true), md);
      ASSERT_TRUE(logits_grad.requires_grad());
    }
    const torch::Tensor logits_fused = MatchLogits(g1, g2, md);
    ASSERT_FALSE(logits_fused.requires_grad());
    EXPECT_EQ(logits_fused.sizes(), logits_grad.sizes());
    constexpr double kLogitTol = 1e-4;  // logits reach 1 / kMatchTemperature = 10
    EXPECT_NEAR((logits_fused - logits_grad).abs().max().item<double>(), 0.0, kLogitTol) << md;
    EXPECT_TRUE(torch::equal(logits_fused.lt(-1e3), logits_grad.lt(-1e3))) << md;
  }
  // Logits with a peak at the border of the candidate grid, and random ones.
  torch::Tensor logits = torch::randn({2, 49, 5, 7}) * 3.0;
  logits.select(1, 0).narrow(1, 0, 2).add_(20.0);
  const torch::Tensor grad_logits = logits.clone().requires_grad_(true);
  const auto [flow_grad, mass_grad] = SoftArgmaxFlow(grad_logits, 3);
  ASSERT_TRUE(flow_grad.requires_grad());
  torch::NoGradGuard no_grad;
  const auto [flow, mass] = SoftArgmaxFlow(logits, 3);
  EXPECT_NEAR((flow - flow_grad).abs().max().item<double>(), 0.0, kKernelTol);
  EXPECT_NEAR((mass - mass_grad).abs().max().item<double>(), 0.0, kKernelTol);
}

TEST_F(NnTest, InferenceKernelsAreTheSameOnOneThreadAndOnSeveral) {
  // The fused kernels cut their work into blocks on OpenMP's threads (core/parallel.h); each block
  // writes cells of its own, so one thread and several give the same bits. Sizes of the cpu
  // preset's 1/8 level (24 x 80 cells, reach 6) with more rows than blocks of one thread.
  torch::NoGradGuard no_grad;
  const torch::Tensor f1 = torch::randn({1, 32, 24, 80});
  const torch::Tensor f2 = torch::randn({1, 32, 24, 80});
  const int threads_before = ParallelThreads();
  torch::Tensor volume[2], logits[2], flow[2], mass[2];
  for (const int run : {0, 1}) {
    SetParallelThreads(run == 0 ? 1 : 3);
    volume[run] = CostVolume(f1, f2, 6);
    logits[run] = MatchLogits(f1, f2, 6);
    std::tie(flow[run], mass[run]) = SoftArgmaxFlow(logits[run], 6);
  }
  SetParallelThreads(threads_before);
  EXPECT_TRUE(torch::equal(volume[0], volume[1]));
  EXPECT_TRUE(torch::equal(logits[0], logits[1]));
  EXPECT_TRUE(torch::equal(flow[0], flow[1]));
  EXPECT_TRUE(torch::equal(mass[0], mass[1]));
}

TEST_F(NnTest, CorrelationMatchesANaiveLoop) {
  const int md = 2;
  const torch::Tensor f1 = torch::randn({2, 3, 5, 6}), f2 = torch::randn({2, 3, 5, 6});
  const torch::Tensor c = Correlation(f1, f2, md);
  ASSERT_EQ(c.size(1), (2 * md + 1) * (2 * md + 1));
  auto a1 = f1.accessor<float, 4>(), a2 = f2.accessor<float, 4>();
  auto ac = c.accessor<float, 4>();
  for (int b = 0; b < 2; ++b)
    for (int dy = -md; dy <= md; ++dy)
      for (int dx = -md; dx <= md; ++dx)
        for (int y = 0; y < 5; ++y)
          for (int x = 0; x < 6; ++x) {
            double sum = 0.0;
            if (y + dy >= 0 && y + dy < 5 && x + dx >= 0 && x + dx < 6) {
              for (int ch = 0; ch < 3; ++ch) sum += a1[b][ch][y][x] * a2[b][ch][y + dy][x + dx];
            }
            const double mean = sum / 3.0;
            const double expected = mean > 0 ? mean : 0.1 * mean;  // LeakyReLU(0.1)
            ASSERT_NEAR(ac[b][(dy + md) * (2 * md + 1) + (dx + md)][y][x], expected, kTol);
          }
  // A volume too large for the batched product goes shift by shift: spot checks.
  const int big_md = 4, k = 2 * big_md + 1, ch = 16, h = 64, w = 64;
  const torch::Tensor g1 = torch::randn({1, ch, h, w}), g2 = torch::randn({1, ch, h, w});
  const torch::Tensor big = Correlation(g1, g2, big_md);
  ASSERT_EQ(big.sizes(), (std::vector<int64_t>{1, k * k, h, w}));
  auto b1 = g1.accessor<float, 4>(), b2 = g2.accessor<float, 4>();
  auto bc = big.accessor<float, 4>();
  std::mt19937 rng(2);
  for (int n = 0; n < 200; ++n) {
    const int dy = static_cast<int>(rng() % k) - big_md, dx = static_cast<int>(rng() % k) - big_md;
    const int y = static_cast<int>(rng() % h), x = static_cast<int>(rng() % w);
    double sum = 0.0;
    if (y + dy >= 0 && y + dy < h && x + dx >= 0 && x + dx < w) {
      for (int c = 0; c < ch; ++c) sum += b1[0][c][y][x] * b2[0][c][y + dy][x + dx];
    }
    const double mean = sum / ch;
    ASSERT_NEAR(bc[0][(dy + big_md) * k + (dx + big_md)][y][x], mean > 0 ? mean : 0.1 * mean, kTol);
  }
}

TEST_F(NnTest, SpatialSoftmaxSumsToOnePerChannel) {
  const torch::Tensor s = SpatialSoftmax(torch::randn({2, 7, 4, 5}) * 10);
  EXPECT_NEAR(s.sum({2, 3}).sub(1).abs().max().item<double>(), 0.0, kTol);
  EXPECT_GE(s.min().item<double>(), 0.0);
}

TEST_F(NnTest, WarpByAKnownShift) {
  const torch::Tensor f = torch::arange(20, torch::kFloat).view({1, 1, 4, 5});
  torch::Tensor flow = torch::zeros({1, 2, 4, 5});
  EXPECT_NEAR((Warp(f, flow) - f).abs().max().item<double>(), 0.0, kTol);
  flow.select(1, 0).fill_(1.0);  // sample one pixel to the right
  const torch::Tensor w = Warp(f, flow);
  EXPECT_NEAR(w[0][0][1][2].item<double>(), f[0][0][1][3].item<double>(), kTol);
  EXPECT_NEAR(w[0][0][1][4].item<double>(), 0.0, kTol);  // outside: masked
}

TEST_F(NnTest, LossesAtKnownValues) {
  const torch::Tensor q_id = torch::tensor({{1.0f, 0.0f, 0.0f, 0.0f}});
  const float half = static_cast<float>(std::sin(0.25)), cosh = static_cast<float>(std::cos(0.25));
  const torch::Tensor q_half_rad = torch::tensor({{cosh, half, 0.0f, 0.0f}});  // 0.5 rad about x
  EXPECT_NEAR(QuaternionAngleLoss(q_half_rad, q_id).item<double>(), 0.5, 1e-5);
  EXPECT_NEAR(QuaternionAngleLoss(-q_half_rad, q_id).item<double>(), 0.5, 1e-5);  // sign-free
  EXPECT_NEAR(QuaternionAngleLoss(q_id, q_id).item<double>(), 0.0, 1e-5);
  // Smooth-L1: 0.5 d^2 below 1, |d| - 0.5 above; summed over xyz.
  const torch::Tensor t =
      TranslationLoss(torch::tensor({{0.5f, 2.0f, 0.0f}}), torch::zeros({1, 3}));
  EXPECT_NEAR(t.item<double>(), 0.125 + 1.5, 1e-6);
  EXPECT_NEAR(
      PoseLoss(q_half_rad, torch::tensor({{0.5f, 2.0f, 0.0f}}), q_id, torch::zeros({1, 3}), 10.0)
          .item<double>(),
      1.625 + 5.0, 1e-4);
  const torch::Tensor lw = LearnedWeightLoss(torch::tensor(2.0), torch::tensor(3.0),
                                             torch::tensor({0.0}), torch::tensor({-2.5}));
  EXPECT_NEAR(lw.item<double>(), 2.0 + 0.0 + std::exp(2.5) * 3.0 - 2.5, 1e-4);
  torch::Tensor pred = torch::zeros({1, 2, 2, 2}), gt = torch::zeros({1, 2, 2, 2});
  gt[0][0][0][0] = 3.0f;
  gt[0][1][0][0] = 4.0f;    // EPE 5 at (0, 0)
  gt[0][0][1][1] = 100.0f;  // masked out
  torch::Tensor mask = torch::zeros({1, 1, 2, 2});
  mask[0][0][0][0] = 1.0f;
  mask[0][0][0][1] = 1.0f;
  EXPECT_NEAR(MaskedFlowEpe(pred, gt, mask).item<double>(), 2.5, 1e-5);
  EXPECT_NEAR(MaskedFlowEpe(pred, gt, torch::zeros({1, 1, 2, 2})).item<double>(), 0.0, 1e-9);
}

TEST_F(NnTest, ATinyOverfitHalvesTheLoss) {
  PoseNet net(TestOptions());
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  const torch::Tensor rgb = torch::randn({4, 3, 64, 192}), depth = torch::rand({4, 1, 64, 192});
  const torch::Tensor t_gt = torch::randn({4, 3}) * 0.5;
  const torch::Tensor q_gt = torch::nn::functional::normalize(
      torch::tensor({{1.0f, 0.05f, -0.02f, 0.03f}}).repeat({4, 1}) + torch::randn({4, 4}) * 0.02,
      torch::nn::functional::NormalizeFuncOptions().dim(1));
  const torch::Tensor flow_gt = torch::randn({4, 2, 64, 192}) * 2;
  const torch::Tensor mask = (depth > 0.7).to(torch::kFloat);
  auto loss_of = [&] {
    const PoseNetOutput out = net->forward(rgb, depth);
    return PoseLoss(out.rotation_wxyz, out.translation, q_gt, t_gt, 1.0) +
           0.1 * MaskedFlowEpe(out.flow_px, flow_gt, mask);
  };
  const double first = loss_of().item<double>();
  for (int step = 0; step < 60; ++step) {
    adam.zero_grad();
    torch::Tensor loss = loss_of();
    loss.backward();
    adam.step();
  }
  EXPECT_LT(loss_of().item<double>(), 0.5 * first);
}

TEST_F(NnTest, CheckpointRoundTripIsBitIdentical) {
  test::TempDir dir;
  PoseNet net(TestOptions());
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  SaveCheckpoint(dir / "a.ckpt", net, 42, &adam);
  torch::manual_seed(7);
  PoseNet other(TestOptions());
  torch::optim::Adam other_adam(other->parameters(), torch::optim::AdamOptions(1e-3));
  EXPECT_EQ(LoadCheckpoint(dir / "a.ckpt", other, &other_adam), 42);
  torch::NoGradGuard no_grad;
  const torch::Tensor rgb = torch::randn({1, 3, 64, 192}), depth = torch::rand({1, 1, 64, 192});
  const PoseNetOutput a = net->forward(rgb, depth), b = other->forward(rgb, depth);
  EXPECT_TRUE(torch::equal(a.translation, b.translation));
  EXPECT_TRUE(torch::equal(a.flow_px, b.flow_px));
  EXPECT_TRUE(torch::equal(a.heat, b.heat));
}

TEST_F(NnTest, WrongPresetAndTruncatedCheckpointsGiveClearErrors) {
  test::TempDir dir;
  PoseNet net(TestOptions());
  SaveCheckpoint(dir / "a.ckpt", net, 1);
  PoseNet cpu(PoseNetOptions::Preset("cpu"));
  try {
    LoadCheckpoint(dir / "a.ckpt", cpu);
    FAIL() << "expected an error";
  } catch (const FileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("checkpoint is preset 'custom'"), std::string::npos) << m;
    EXPECT_NE(m.find("the network is preset 'cpu'"), std::string::npos) << m;
  }
  const std::string bytes = ReadTextFile(dir / "a.ckpt");
  test::WriteText(dir / "cut.ckpt", bytes.substr(0, bytes.size() / 2));
  EXPECT_THROW(LoadCheckpoint(dir / "cut.ckpt", net), FileError);
  test::WriteText(dir / "text.ckpt", "not a checkpoint");
  EXPECT_THROW(LoadCheckpoint(dir / "text.ckpt", net), FileError);
  EXPECT_THROW(LoadCheckpoint(dir / "missing.ckpt", net), FileError);
  // Damage inside the weights is caught by the header's checksum before LibTorch reads them.
  std::string damaged = bytes;
  damaged[bytes.size() - 1000] ^= 0x01;
  test::WriteText(dir / "damaged.ckpt", damaged);
  auto error_of = [&](const std::string& path) {
    try {
      LoadCheckpoint(path, net);
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of(dir / "damaged.ckpt").find("checksum mismatch"), std::string::npos);
  // A bare LibTorch archive (what lhmap wrote before checkpoints had a header) is named as such.
  test::WriteText(dir / "bare.ckpt", bytes.substr(bytes.find("\nPK") + 1));
  EXPECT_NE(error_of(dir / "bare.ckpt").find("bare LibTorch archive"), std::string::npos);
}

TEST_F(NnTest, InitialWeightsLoadAcrossDecodersButNotAcrossShapes) {
  test::TempDir dir;
  PoseNet latent(TestOptions());
  SaveCheckpoint(dir / "latent.ckpt", latent, 5);
  PoseNet c2f(CoarseToFine(TestOptions()));
  EXPECT_THROW(LoadCheckpoint(dir / "latent.ckpt", c2f), FileError);
  EXPECT_EQ(LoadModuleWeights(dir / "latent.ckpt", *c2f, PoseNetIdentity(c2f->options())), 5);
  const auto a = latent->named_parameters(), b = c2f->named_parameters();
  ASSERT_EQ(a.size(), b.size());
  for (const auto& p : a) EXPECT_TRUE(torch::equal(p.value(), *b.find(p.key()))) << p.key();
  PoseNetOptions wider = TestOptions();
  wider.encoder_channels = {4, 8, 8, 16, 16, 24};
  PoseNet other(wider);
  try {
    LoadModuleWeights(dir / "latent.ckpt", *other, PoseNetIdentity(other->options()));
    FAIL() << "expected an error";
  } catch (const FileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("latent.ckpt"), std::string::npos) << m;
    EXPECT_NE(m.find("another shape"), std::string::npos) << m;
  }
}

TEST_F(NnTest, InitialWeightsLoadIntoANetworkWithAddedModules) {
  test::TempDir dir;
  PoseNet latent(TestOptions());
  SaveCheckpoint(dir / "latent.ckpt", latent, 5);
  PoseNet match(Matching(TestOptions()));
  // Parameters the file lacks are an error unless the caller takes the list of them.
  EXPECT_THROW(LoadModuleWeights(dir / "latent.ckpt", *match, PoseNetIdentity(match->options())),
               FileError);
  std::vector<std::string> missing;
  EXPECT_EQ(
      LoadModuleWeights(dir / "latent.ckpt", *match, PoseNetIdentity(match->options()), &missing),
      5);
  std::sort(missing.begin(), missing.end());
  EXPECT_EQ(missing, (std::vector<std::string>{"match_depth.0.bias", "match_depth.0.weight",
                                               "match_depth.2.bias", "match_depth.2.weight",
                                               "match_rgb.0.bias", "match_rgb.0.weight",
                                               "match_rgb.2.bias", "match_rgb.2.weight"}));
  const auto a = latent->named_parameters();
  for (const auto& p : match->named_parameters()) {
    if (p.key().rfind("match_", 0) == 0) continue;
    EXPECT_TRUE(torch::equal(p.value(), *a.find(p.key()))) << p.key();
  }
}

TEST_F(NnTest, CheckpointHeaderIsReadableText) {
  test::TempDir dir;
  PoseNet net(TestOptions());
  SaveCheckpoint(dir / "a.ckpt", net, 42);
  std::string payload;
  const CheckpointHeader h = ReadCheckpointFile(dir / "a.ckpt", &payload);
  EXPECT_EQ(h.format, "lhmap-posenet-v1");
  EXPECT_EQ(h.preset, net->options().preset);
  EXPECT_EQ(h.architecture, net->options().Fingerprint());
  EXPECT_EQ(h.step, 42);
  EXPECT_EQ(payload.compare(0, 2, "PK"), 0);  // the payload is LibTorch's zip archive
}

}  // namespace
}  // namespace lhmap::nn
