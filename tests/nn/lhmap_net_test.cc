// The LHMap generation network on the tiny simulated sequence.
#include "lhmap/nn/lhmap_net.h"

#include <gtest/gtest.h>

#include <cmath>

#include "lhmap/core/config.h"
#include "lhmap/nn/tensor_image.h"
#include "lhmap/nn/training_data.h"
#include "lhmap/sim/simulator.h"
#include "nn_test_util.h"
#include "test_util.h"

namespace lhmap::nn {
namespace {

torch::Tensor Chw(const cv::Mat& m) { return ImageToChw(m).unsqueeze(0); }

TEST(LHMapNet, SelectsTopNAmongPointsVisibleInBothViewsAndLearns) {
  test::TempDir dir;
  test::SimulateTiny(dir.path(), 2);
  const SequenceSamples samples(dir.path(), "00", "", test::TinySampleOptions(0.5, 2.0));
  std::mt19937_64 rng(5);
  const MappingSample m = samples.BuildMapping(1, rng);
  const int visible = cv::countNonZero(m.both_visible);
  ASSERT_GT(visible, 200);
  // A pixel visible in both views maps to a perturbed pixel holding a point.
  for (int y = 0; y < m.both_visible.rows; ++y)
    for (int x = 0; x < m.both_visible.cols; ++x)
      if (m.both_visible.at<float>(y, x) > 0) {
        const cv::Vec2f q = m.gt_to_init.at<cv::Vec2f>(y, x);
        ASSERT_GT(m.base.depth.at<float>(static_cast<int>(q[1]), static_cast<int>(q[0])), 0.0f);
        ASSERT_GE(m.gt_map_index.at<int32_t>(y, x), 0);
      }

  torch::manual_seed(2);
  LHMapNetOptions o = test::TinyLHMapNetOptions();
  o.top_n = 100;
  LHMapNet net(o, test::TinyPoseNetOptions());
  const torch::Tensor rgb = Chw(m.base.rgb), init = Chw(m.base.depth), gt = Chw(m.gt_depth);
  const torch::Tensor both = Chw(m.both_visible), map = Chw(m.gt_to_init);
  const LHMapNetOutput out = net->forward(rgb, init, gt, both, map);
  EXPECT_EQ(out.selected_gt.sum().item<int>(), 100);
  EXPECT_EQ((out.selected_gt * (1 - both)).sum().item<double>(), 0.0);  // only visible pixels
  EXPECT_GT(out.selected_init.sum().item<int>(), 90);  // a few may share a perturbed pixel
  EXPECT_EQ((out.selected_init * (init <= 0).to(torch::kFloat)).sum().item<double>(), 0.0);
  EXPECT_NEAR(out.score.sum().item<double>(), o.heat_out_channels, 1e-3);

  // Training lowers alpha L_p0 + beta L_p1 on this sample.
  const Eigen::Quaterniond& q = m.base.correction.rotation;
  const torch::Tensor q_gt =
      torch::tensor({{static_cast<float>(q.w()), static_cast<float>(q.x()),
                      static_cast<float>(q.y()), static_cast<float>(q.z())}});
  const Eigen::Vector3d& t = m.base.correction.translation;
  const torch::Tensor t_gt = torch::tensor(
      {{static_cast<float>(t.x()), static_cast<float>(t.y()), static_cast<float>(t.z())}});
  LossOptions loss;
  loss.lambda = 10.0;
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  const double first =
      LHMapLoss(net->forward(rgb, init, gt, both, map), q_gt, t_gt, loss).item<double>();
  for (int k = 0; k < 40; ++k) {
    adam.zero_grad();
    torch::Tensor l = LHMapLoss(net->forward(rgb, init, gt, both, map), q_gt, t_gt, loss);
    l.backward();
    adam.step();
  }
  EXPECT_LT(LHMapLoss(net->forward(rgb, init, gt, both, map), q_gt, t_gt, loss).item<double>(),
            0.5 * first);
}

// A 4x4 frame with two points visible in both views: the point at ground-truth pixel (0, 0) lies
// at perturbed pixel (3, 3) and the one at (1, 2) at (2, 1). The localizer's flow is right at
// perturbed pixel (3, 3) and `bad_px` off at (2, 1) and everywhere else.
struct HeatTargetFrame {
  torch::Tensor flow_px = torch::zeros({1, 2, 4, 4}), flow_gt = torch::zeros({1, 2, 4, 4});
  torch::Tensor mask = torch::ones({1, 1, 4, 4}), both = torch::zeros({1, 1, 4, 4});
  torch::Tensor gt_to_init = torch::zeros({1, 2, 4, 4});
  explicit HeatTargetFrame(double bad_px) {
    flow_px.fill_(bad_px / std::sqrt(2.0));
    flow_px.index_put_({0, torch::indexing::Slice(), 3, 3}, 0.0);
    both.index_put_({0, 0, 0, 0}, 1.0);
    both.index_put_({0, 0, 2, 1}, 1.0);
    gt_to_init.index_put_({0, torch::indexing::Slice(), 0, 0}, torch::tensor({3.0f, 3.0f}));
    gt_to_init.index_put_({0, torch::indexing::Slice(), 2, 1}, torch::tensor({2.0f, 1.0f}));
  }
  torch::Tensor Loss(const torch::Tensor& score, double scale_px) const {
    return HeatFlowTargetLoss(score, flow_px, flow_gt, mask, both, gt_to_init, scale_px);
  }
};

TEST(HeatFlowTargetLoss, IsTheCrossEntropyAgainstTheFlowErrorAtThePerturbedPixel) {
  constexpr double kBadPx = 2.0, kScalePx = 1.0, kTolerance = 1e-5;
  const HeatTargetFrame f(kBadPx);
  // The target: exp(-e / scale) normalised over the two points, e read at the perturbed pixel.
  const double good = 1.0 / (1.0 + std::exp(-kBadPx / kScalePx)), bad = 1.0 - good;
  torch::Tensor at_target = torch::zeros({1, 1, 4, 4});
  at_target.index_put_({0, 0, 0, 0}, good);
  at_target.index_put_({0, 0, 2, 1}, bad);
  const double entropy = -(good * std::log(good) + bad * std::log(bad));
  // The heat's scale does not matter (it is normalised): 64 channels sum to 64.
  EXPECT_NEAR(f.Loss(64.0 * at_target, kScalePx).item<double>(), entropy, kTolerance);
  // Any other heat costs more: uniform over the frame, or swapped between the two points.
  EXPECT_GT(f.Loss(torch::ones({1, 1, 4, 4}), kScalePx).item<double>(), entropy + 0.1);
  torch::Tensor swapped = torch::zeros({1, 1, 4, 4});
  swapped.index_put_({0, 0, 0, 0}, bad);
  swapped.index_put_({0, 0, 2, 1}, good);
  EXPECT_GT(f.Loss(swapped, kScalePx).item<double>(), entropy + 0.1);
  // A larger scale flattens the target towards equal weights (its entropy towards log 2).
  torch::Tensor even = torch::zeros({1, 1, 4, 4});
  even.index_put_({0, 0, 0, 0}, 0.5);
  even.index_put_({0, 0, 2, 1}, 0.5);
  EXPECT_NEAR(f.Loss(even, 1e3).item<double>(), std::log(2.0), 1e-3);
}

TEST(HeatFlowTargetLoss, ItsGradientRaisesTheHeatWhereTheFlowIsRight) {
  const HeatTargetFrame f(3.0);
  const torch::Tensor logits = torch::zeros({1, 1, 4, 4}, torch::requires_grad());
  const torch::Tensor score = torch::softmax(logits.flatten(1), 1).view({1, 1, 4, 4});
  f.Loss(score, 1.0).backward();
  const torch::Tensor g = logits.grad();
  EXPECT_LT(g[0][0][0][0].item<double>(), 0.0);  // the point whose flow is right: up
  EXPECT_LT(g[0][0][0][0].item<double>(), g[0][0][2][1].item<double>());
  EXPECT_GT(g[0][0][3][3].item<double>(), 0.0);  // a pixel without a point visible in both: down
}

TEST(HeatFlowTargetLoss, RefusesShapesThatDoNotFit) {
  const HeatTargetFrame f(1.0);
  EXPECT_THROW(f.Loss(torch::ones({1, 1, 4, 5}), 1.0), std::invalid_argument);
  EXPECT_THROW(HeatFlowTargetLoss(torch::ones({1, 1, 4, 4}), f.flow_px.narrow(1, 0, 1), f.flow_gt,
                                  f.mask, f.both, f.gt_to_init, 1.0),
               std::invalid_argument);
}

}  // namespace
}  // namespace lhmap::nn
