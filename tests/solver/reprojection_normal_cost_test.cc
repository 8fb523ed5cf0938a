// The 7-residual normal-equation block must have the same cost and gradient as one
// ReprojectionError block per point with ScaledLoss(rho, w_i) (the reference formulation), and the
// Gauss-Newton matrix of the rescaled residuals rt_i = sqrt(w_i rho(s_i) / s_i) r_i, checked
// against numeric differentiation.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>

#include "lhmap/core/parallel.h"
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

// The reference (one ReprojectionError block per point with ScaledLoss(make_loss(), w_i)) and the
// reduced problem (one ReprojectionNormalCost with `loss`) over the same points and weights, both
// at the pose block `x` with the pose manifold.
void AddBothForms(const SyntheticProblem& p, const std::vector<double>& weights, double sigma_px,
                  const std::function<ceres::LossFunction*()>& make_loss,
                  const ceres::LossFunction* loss, PoseBlock* x, ceres::Problem* reference,
                  ceres::Problem* reduced) {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> targets;
  for (size_t i = 0; i < p.correspondences.size(); ++i) {
    const Correspondence& c = p.correspondences[i];
    reference->AddResidualBlock(
        ReprojectionError::Create(c.point_in_map, c.target_px, p.camera, sigma_px),
        new ceres::ScaledLoss(make_loss(), weights[i], ceres::TAKE_OWNERSHIP), x->data());
    points.push_back(c.point_in_map);
    targets.push_back(c.target_px);
  }
  auto* cost = new ReprojectionNormalCost(p.camera, sigma_px, points, targets, weights);
  cost->set_loss(loss);
  reduced->AddResidualBlock(cost, nullptr, x->data());
  reference->SetManifold(x->data(), NewPoseManifold());
  reduced->SetManifold(x->data(), NewPoseManifold());
}

std::vector<double> WeightsOf(const SyntheticProblem& p) {
  std::vector<double> w;
  for (const auto& c : p.correspondences) w.push_back(c.weight);
  return w;
}

std::vector<Eigen::Vector3d> PointsOf(const SyntheticProblem& p) {
  std::vector<Eigen::Vector3d> points;
  for (const auto& c : p.correspondences) points.push_back(c.point_in_map);
  return points;
}

std::vector<Eigen::Vector2d> TargetsOf(const SyntheticProblem& p) {
  std::vector<Eigen::Vector2d> targets;
  for (const auto& c : p.correspondences) targets.push_back(c.target_px);
  return targets;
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
    AddBothForms(p, WeightsOf(p), 1.5, make_loss, shared_loss.get(), &x, &reference, &reduced);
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

// The cost evaluates its points in groups of kLanes, padding the last group, and in blocks of 512
// points: counts that are not a multiple of either must give the per-point reference's cost and
// gradient too.
TEST(ReprojectionNormalCost, AnyNumberOfPointsMatchesThePerPointCost) {
  for (int n : {1, 2, 3, 5, 6, 7, 301, 1029}) {
    std::mt19937_64 rng(11 + n);
    const SyntheticProblem p = MakeSyntheticProblem(rng, n, 2.0, 0.0, 1.0);
    ASSERT_EQ(p.correspondences.size(), static_cast<size_t>(n));
    PoseBlock x = ToPoseBlock(PerturbPose(rng, p.gt_cam_from_map, 0.3, 1.0));
    std::vector<double> weights;
    for (int i = 0; i < n; ++i) weights.push_back(0.5 + 0.1 * (i % 7));
    ceres::Problem::Options keep;
    keep.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    ceres::Problem reference(keep), reduced;
    ceres::CauchyLoss loss(3.0);
    AddBothForms(
        p, weights, 1.0, [] { return new ceres::CauchyLoss(3.0); }, &loss, &x, &reference,
        &reduced);
    const Evaluated a = EvaluateProblem(&reduced), b = EvaluateProblem(&reference);
    EXPECT_NEAR(a.cost, b.cost, kRelTol * b.cost) << n << " points";
    ExpectRelNear(a.gradient, b.gradient, ("gradient, " + std::to_string(n) + " points").c_str());
  }
}

struct Evaluation {
  bool ok = false;
  Eigen::Matrix<double, 7, 1> residuals;
  Eigen::Matrix<double, 7, 7, Eigen::RowMajor> jacobian;
};

Evaluation EvaluateAt(const ceres::CostFunction& cost, const PoseBlock& x, bool with_jacobian) {
  Evaluation e;
  const double* params[] = {x.data()};
  double* jacobians[] = {e.jacobian.data()};
  e.ok = cost.Evaluate(params, e.residuals.data(), with_jacobian ? jacobians : nullptr);
  return e;
}

// An evaluation at the pose of the one before it reuses that one's per-point values (the
// Jacobian after a candidate's cost): it must give what a fresh evaluation gives, and a new loss
// or another cost must not see the values of the former.
TEST(ReprojectionNormalCost, ReusedValuesGiveWhatAFreshEvaluationGives) {
  std::mt19937_64 rng(5);
  const SyntheticProblem p = MakeSyntheticProblem(rng, 203, 2.0, 0.3, 0.4);
  const std::vector<Eigen::Vector3d> points = PointsOf(p);
  const std::vector<Eigen::Vector2d> targets = TargetsOf(p);
  const std::vector<double> weights = WeightsOf(p);
  ceres::CauchyLoss cauchy(3.0);
  ceres::HuberLoss huber(1.0);
  ReprojectionNormalCost first(p.camera, 1.0, points, targets, weights);
  ReprojectionNormalCost fresh(p.camera, 1.0, points, targets, weights);
  first.set_loss(&cauchy);
  fresh.set_loss(&cauchy);
  const PoseBlock x = ToPoseBlock(PerturbPose(rng, p.gt_cam_from_map, 0.5, 2.0));
  const PoseBlock y = ToPoseBlock(PerturbPose(rng, p.gt_cam_from_map, 0.5, 2.0));

  const Evaluation cost_only = EvaluateAt(first, x, false);
  const Evaluation after_cost = EvaluateAt(first, x, true);  // reuses cost_only's values
  const Evaluation from_scratch = EvaluateAt(fresh, x, true);
  ASSERT_TRUE(cost_only.ok && after_cost.ok && from_scratch.ok);
  EXPECT_EQ(after_cost.residuals, from_scratch.residuals);
  EXPECT_EQ(after_cost.jacobian, from_scratch.jacobian);
  EXPECT_NEAR(cost_only.residuals[6], from_scratch.residuals.norm(),
              1e-12 * from_scratch.residuals.norm());

  // Another pose in between, then back: the same values again.
  EXPECT_TRUE(EvaluateAt(first, y, true).ok);
  EXPECT_EQ(EvaluateAt(first, x, true).jacobian, from_scratch.jacobian);

  // A new loss at the same pose gives the new loss's cost, as a fresh cost with it does.
  first.set_loss(&huber);
  fresh.set_loss(&huber);
  const Evaluation with_huber = EvaluateAt(first, x, true);
  EXPECT_EQ(with_huber.residuals, EvaluateAt(fresh, x, true).residuals);
  EXPECT_NE(with_huber.residuals[6], from_scratch.residuals[6]);

  // Another cost (other points) at the same pose, on the same thread, gets its own values.
  std::vector<double> doubled(weights);
  for (double& w : doubled) w *= 2.0;
  ReprojectionNormalCost other(p.camera, 1.0, points, targets, doubled);
  other.set_loss(&huber);
  EXPECT_NEAR(EvaluateAt(other, x, false).residuals[6],
              std::sqrt(2.0) * with_huber.residuals.norm(), 1e-9 * with_huber.residuals.norm());
}

// The points' blocks run on OpenMP's threads and are added in block order: one thread and
// several give the same bits, and a point behind the camera in any block fails the evaluation.
TEST(ReprojectionNormalCost, IsTheSameOnOneThreadAndOnSeveral) {
  std::mt19937_64 rng(8);
  const SyntheticProblem p = MakeSyntheticProblem(rng, 1500, 2.0, 0.3, 0.4);
  const std::vector<Eigen::Vector3d> points = PointsOf(p);
  const std::vector<Eigen::Vector2d> targets = TargetsOf(p);
  const std::vector<double> weights = WeightsOf(p);
  ceres::CauchyLoss cauchy(3.0);
  const PoseBlock x = ToPoseBlock(PerturbPose(rng, p.gt_cam_from_map, 0.5, 2.0));
  std::vector<Eigen::Vector3d> one_behind = PointsOf(p);
  one_behind[1400] = FromPoseBlock(x.data()).Inverse() * Eigen::Vector3d(0.0, 0.0, -5.0);
  const int threads_before = ParallelThreads();
  Evaluation e[2];
  bool behind_ok[2];
  for (const int run : {0, 1}) {
    SetParallelThreads(run == 0 ? 1 : 3);
    ReprojectionNormalCost cost(p.camera, 1.0, points, targets, weights);
    cost.set_loss(&cauchy);
    e[run] = EvaluateAt(cost, x, true);
    ReprojectionNormalCost behind(p.camera, 1.0, one_behind, targets, weights);
    behind_ok[run] = EvaluateAt(behind, x, true).ok;
  }
  SetParallelThreads(threads_before);
  ASSERT_TRUE(e[0].ok && e[1].ok);
  EXPECT_EQ(e[0].residuals, e[1].residuals);
  EXPECT_EQ(e[0].jacobian, e[1].jacobian);
  EXPECT_FALSE(behind_ok[0]);
  EXPECT_FALSE(behind_ok[1]);
}

TEST(ReprojectionNormalCost, RefusesTargetsOrWeightsOfAnotherCount) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  EXPECT_THROW(ReprojectionNormalCost(cam, 1.0, {{0, 0, 5}, {1, 0, 5}}, {{320, 240}}, {1.0, 1.0}),
               std::invalid_argument);
  EXPECT_THROW(ReprojectionNormalCost(cam, 1.0, {{0, 0, 5}}, {{320, 240}}, {1.0, 1.0}),
               std::invalid_argument);
}

TEST(ReprojectionNormalCost, PointBehindTheCameraFailsTheEvaluation) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  ReprojectionNormalCost cost(cam, 1.0, {{0, 0, 5}, {0, 0, -5}}, {{320, 240}, {320, 240}},
                              {1.0, 1.0});
  const PoseBlock x = ToPoseBlock(Rigid3d());
  const double* params[] = {x.data()};
  double residuals[7];
  EXPECT_FALSE(cost.Evaluate(params, residuals, nullptr));
  EXPECT_FALSE(cost.Evaluate(params, residuals, nullptr));  // also when the values are reused
  EXPECT_FALSE(EvaluateAt(cost, x, true).ok);
}

}  // namespace
}  // namespace lhmap
