// The 7-residual normal-equation block must have the same cost and gradient as one
// ReprojectionError block per point with ScaledLoss(rho, w_i) (the reference formulation), and the
// Gauss-Newton matrix of the rescaled residuals rt_i = sqrt(w_i rho(s_i) / s_i) r_i, checked
// against numeric differentiation.
#include <gtest/gtest.h>

#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/synthetic.h"

namespace lhmap {
namespace {

constexpr double kRelTol = 1e-8;

struct Evaluated {
  double cost;
  Eigen::VectorXd gradient;  // tangent space
  Eigen::MatrixXd jtj;       // tangent space
};

Evaluated EvaluateProblem(ceres::Problem* problem) {
  Evaluated e;
  std::vector<double> gradient;
  ceres::CRSMatrix jacobian;
  problem->Evaluate(ceres::Problem::EvaluateOptions(), &e.cost, nullptr, &gradient, &jacobian);
  e.gradient = Eigen::Map<Eigen::VectorXd>(gradient.data(), gradient.size());
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jacobian.num_rows, jacobian.num_cols);
  for (int r = 0; r < jacobian.num_rows; ++r)
    for (int k = jacobian.rows[r]; k < jacobian.rows[r + 1]; ++k)
      j(r, jacobian.cols[k]) = jacobian.values[k];
  e.jtj = j.transpose() * j;
  return e;
}

void ExpectRelNear(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const char* what) {
  const double scale = std::max(1.0, b.cwiseAbs().maxCoeff());
  EXPECT_LT((a - b).cwiseAbs().maxCoeff() / scale, kRelTol) << what << "\n" << a << "\nvs\n" << b;
}

// sum_i J_i^T J_i with J_i the central-difference tangent Jacobian of rt_i.
Matrix6d NumericGaussNewton(const SyntheticProblem& p, const PoseBlock& x, double sigma_px,
                            const ceres::LossFunction* loss) {
  constexpr double kStep = 1e-6;
  PoseManifold manifold;
  auto rt = [&](const Correspondence& c, const PoseBlock& at) {
    ReprojectionError f(c.point_in_map, c.target_px, p.camera, sigma_px);
    Eigen::Vector2d r;
    f(at.data(), r.data());
    const double s = r.squaredNorm();
    double rho[3] = {s, 1.0, 0.0};
    if (loss != nullptr) loss->Evaluate(s, rho);
    return Eigen::Vector2d(std::sqrt(c.weight * rho[0] / s) * r);
  };
  Matrix6d h = Matrix6d::Zero();
  for (const auto& c : p.correspondences) {
    Eigen::Matrix<double, 2, 6> j;
    for (int k = 0; k < 6; ++k) {
      double dp[6] = {0, 0, 0, 0, 0, 0}, dm[6] = {0, 0, 0, 0, 0, 0};
      dp[k] = kStep;
      dm[k] = -kStep;
      PoseBlock xp, xm;
      manifold.Plus(x.data(), dp, xp.data());
      manifold.Plus(x.data(), dm, xm.data());
      j.col(k) = (rt(c, xp) - rt(c, xm)) / (2 * kStep);
    }
    h += j.transpose() * j;
  }
  return h;
}

class NormalCostMatchesPerPoint : public ::testing::TestWithParam<const char*> {};

TEST_P(NormalCostMatchesPerPoint, CostGradientAndGaussNewtonMatrix) {
  std::mt19937_64 rng(3);
  const SyntheticProblem p = MakeSyntheticProblem(rng, 300, 2.0, 0.3, 0.4);
  const std::string loss_name = GetParam();
  auto make_loss = [&]() -> ceres::LossFunction* {
    if (loss_name == "cauchy") return new ceres::CauchyLoss(3.0);
    if (loss_name == "huber") return new ceres::HuberLoss(3.0);
    return nullptr;
  };
  std::unique_ptr<ceres::LossFunction> shared_loss(make_loss());
  for (int trial = 0; trial < 5; ++trial) {
    PoseBlock x = ToPoseBlock(PerturbPose(rng, p.gt_cam_from_map, 0.5, 2.0));
    ceres::Problem::Options keep;
    keep.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem reference(keep), reduced;
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> targets;
    std::vector<double> weights;
    for (const auto& c : p.correspondences) {
      reference.AddResidualBlock(
          ReprojectionError::Create(c.point_in_map, c.target_px, p.camera, 1.5),
          new ceres::ScaledLoss(make_loss(), c.weight, ceres::TAKE_OWNERSHIP), x.data());
      points.push_back(c.point_in_map);
      targets.push_back(c.target_px);
      weights.push_back(c.weight);
    }
    auto* cost = new ReprojectionNormalCost(p.camera, 1.5, points, targets, weights);
    cost->set_loss(shared_loss.get());
    reduced.AddResidualBlock(cost, nullptr, x.data());
    reference.SetManifold(x.data(), NewPoseManifold());
    reduced.SetManifold(x.data(), NewPoseManifold());
    const Evaluated a = EvaluateProblem(&reduced), b = EvaluateProblem(&reference);
    EXPECT_NEAR(a.cost, b.cost, kRelTol * b.cost);
    ExpectRelNear(a.gradient, b.gradient, "gradient");
    // Without a loss the reference's J^T J is the same; with one, Ceres' per-block path applies
    // Triggs' corrector instead, so compare against the numeric Jacobians of rt_i.
    if (loss_name == "none") ExpectRelNear(a.jtj, b.jtj, "J^T J");
    const Matrix6d numeric = NumericGaussNewton(p, x, 1.5, shared_loss.get());
    const double scale = numeric.cwiseAbs().maxCoeff();
    EXPECT_LT((a.jtj - numeric).cwiseAbs().maxCoeff() / scale, 1e-6) << a.jtj << "\n" << numeric;
    // Residual-only evaluation gives the same cost.
    double cost_only = 0;
    reduced.Evaluate(ceres::Problem::EvaluateOptions(), &cost_only, nullptr, nullptr, nullptr);
    EXPECT_NEAR(cost_only, b.cost, kRelTol * b.cost);
  }
}

INSTANTIATE_TEST_SUITE_P(Losses, NormalCostMatchesPerPoint,
                         ::testing::Values("none", "huber", "cauchy"));

TEST(ReprojectionNormalCost, PointBehindTheCameraFailsTheEvaluation) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  ReprojectionNormalCost cost(cam, 1.0, {{0, 0, 5}, {0, 0, -5}}, {{320, 240}, {320, 240}},
                              {1.0, 1.0});
  const PoseBlock x = ToPoseBlock(Rigid3d());
  const double* params[] = {x.data()};
  double residuals[7];
  EXPECT_FALSE(cost.Evaluate(params, residuals, nullptr));
}

}  // namespace
}  // namespace lhmap
