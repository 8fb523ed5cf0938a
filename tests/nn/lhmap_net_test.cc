// The LHMap generation network on the tiny simulated sequence.
#include "lhmap/nn/lhmap_net.h"

#include <gtest/gtest.h>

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
  SampleOptions so;
  so.input_height = 64;
  so.input_width = 192;
  so.resize_scale = 0.3;
  so.max_t_m = 0.5;
  so.max_r_deg = 2.0;
  const SequenceSamples samples(dir.path(), "00", "", so);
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

}  // namespace
}  // namespace lhmap::nn
