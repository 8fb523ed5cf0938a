// Jacobians of every residual against central numeric differences, in the tangent space of the
// pose manifold (what the solver actually uses), and the manifold's own identities.
#include <gtest/gtest.h>

#include <functional>

#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/relocalization_factor.h"
#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kStep = 1e-6;            // central-difference step in the tangent space
constexpr double kJacobianRelTol = 1e-5;  // relative to the Jacobian's largest entry
constexpr int kTrials = 20;

using Residual = std::function<Eigen::VectorXd(const std::vector<PoseBlock>&)>;

// Tangent-space Jacobian of `cost` w.r.t. block `b`: the analytic (autodiff) ambient Jacobian times
// the manifold's PlusJacobian, against numeric differences of r(Plus(x_b, delta)).
void CheckTangentJacobian(const ceres::CostFunction& cost, std::vector<PoseBlock> blocks,
                          const std::vector<int>& block_sizes) {
  const int m = cost.num_residuals();
  std::vector<const double*> params;
  for (auto& b : blocks) params.push_back(b.data());
  auto evaluate = [&](const std::vector<PoseBlock>& x) {
    Eigen::VectorXd r(m);
    std::vector<const double*> p;
    for (auto& b : x) p.push_back(b.data());
    EXPECT_TRUE(cost.Evaluate(p.data(), r.data(), nullptr));
    return r;
  };
  std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac;
  std::vector<double*> jac_ptrs;
  for (int s : block_sizes) {
    jac.emplace_back(m, s);
    jac_ptrs.push_back(jac.back().data());
  }
  Eigen::VectorXd r(m);
  ASSERT_TRUE(cost.Evaluate(params.data(), r.data(), jac_ptrs.data()));
  PoseManifold manifold;
  for (size_t b = 0; b < blocks.size(); ++b) {
    ASSERT_EQ(block_sizes[b], 7) << "split-block costs are checked separately";
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> plus_jacobian;
    manifold.PlusJacobian(blocks[b].data(), plus_jacobian.data());
    const Eigen::MatrixXd analytic = jac[b] * plus_jacobian;
    Eigen::MatrixXd numeric(m, 6);
    for (int k = 0; k < 6; ++k) {
      double delta[6] = {0, 0, 0, 0, 0, 0};
      std::vector<PoseBlock> plus = blocks, minus = blocks;
      delta[k] = kStep;
      manifold.Plus(blocks[b].data(), delta, plus[b].data());
      delta[k] = -kStep;
      manifold.Plus(blocks[b].data(), delta, minus[b].data());
      numeric.col(k) = (evaluate(plus) - evaluate(minus)) / (2 * kStep);
    }
    const double scale = std::max(1.0, analytic.cwiseAbs().maxCoeff());
    EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff() / scale, kJacobianRelTol)
        << "block " << b << "\nanalytic\n"
        << analytic << "\nnumeric\n"
        << numeric;
  }
}

Matrix6d RandomSqrtInformation(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Matrix6d a;
  for (int i = 0; i < 36; ++i) a(i) = u(rng);
  const Matrix6d cov = a * a.transpose() + Matrix6d::Identity() * 0.1;
  return SqrtInformation(cov);
}

TEST(PoseManifold, PlusMinusIdentities) {
  std::mt19937_64 rng(1);
  PoseManifold manifold;
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 100; ++i) {
    const PoseBlock x = ToPoseBlock(test::RandomRigid(rng));
    double delta[6], back[6];
    for (double& d : delta) d = u(rng);
    PoseBlock y;
    manifold.Plus(x.data(), delta, y.data());
    manifold.Minus(y.data(), x.data(), back);
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(back[k], delta[k], 1e-9);
  }
}

TEST(PoseManifold, MinusIsTheEvaluationError) {
  std::mt19937_64 rng(2);
  PoseManifold manifold;
  for (int i = 0; i < 100; ++i) {
    const Rigid3d gt = test::RandomRigid(rng, 200.0);
    const Rigid3d est = test::RandomRigid(rng, 0.5) * gt;
    const PoseBlock a = ToPoseBlock(est), b = ToPoseBlock(gt);
    double d[6];
    manifold.Minus(a.data(), b.data(), d);
    const PoseError e = ComputePoseError(est, gt);
    EXPECT_NEAR(Eigen::Vector3d(d[3], d[4], d[5]).norm(), e.translation_m, 1e-9);
    EXPECT_NEAR(Eigen::Vector3d(d[0], d[1], d[2]).norm() * 180.0 / M_PI, e.rotation_deg, 1e-7);
  }
}

TEST(PoseManifold, PlusJacobianMatchesNumeric) {
  std::mt19937_64 rng(3);
  PoseManifold manifold;
  for (int i = 0; i < kTrials; ++i) {
    const PoseBlock x = ToPoseBlock(test::RandomRigid(rng));
    Eigen::Matrix<double, 7, 6, Eigen::RowMajor> analytic;
    manifold.PlusJacobian(x.data(), analytic.data());
    for (int k = 0; k < 6; ++k) {
      double dp[6] = {0, 0, 0, 0, 0, 0}, dm[6] = {0, 0, 0, 0, 0, 0};
      dp[k] = kStep;
      dm[k] = -kStep;
      PoseBlock yp, ym;
      manifold.Plus(x.data(), dp, yp.data());
      manifold.Plus(x.data(), dm, ym.data());
      for (int j = 0; j < 7; ++j) {
        EXPECT_NEAR(analytic(j, k), (yp[j] - ym[j]) / (2 * kStep), 1e-6);
      }
    }
  }
}

TEST(ReprojectionError, ValueIsThePixelOffset) {
  const PinholeCamera cam(500, 400, 320, 240, 640, 480);
  const Eigen::Vector3d X(1.0, -0.5, 10.0);
  const Eigen::Vector2d target(370.0 + 3.0, 220.0 - 4.0);  // true pixel (370, 220) plus (3, -4)
  std::unique_ptr<ceres::CostFunction> cost(ReprojectionError::Create(X, target, cam, 2.0));
  const PoseBlock identity = ToPoseBlock(Rigid3d());
  const double* params[] = {identity.data()};
  double r[2];
  ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
  EXPECT_NEAR(r[0], -1.5, 1e-12);  // (370 - 373) / sigma 2
  EXPECT_NEAR(r[1], 2.0, 1e-12);
}

TEST(ReprojectionError, PointsBehindTheCameraFailTheEvaluation) {
  const PinholeCamera cam(500, 500, 320, 240, 640, 480);
  std::unique_ptr<ceres::CostFunction> cost(
      ReprojectionError::Create({0.0, 0.0, -5.0}, {320.0, 240.0}, cam, 1.0));
  const PoseBlock identity = ToPoseBlock(Rigid3d());
  const double* params[] = {identity.data()};
  double r[2];
  EXPECT_FALSE(cost->Evaluate(params, r, nullptr));
}

TEST(ReprojectionError, TangentJacobian) {
  std::mt19937_64 rng(4);
  const PinholeCamera cam(718.856, 718.856, 607.1928, 185.2157, 1241, 376);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d cam_from_map = test::RandomRigid(rng, 5.0);
    const Eigen::Vector3d X =
        cam_from_map.Inverse() *
        Eigen::Vector3d(test::RandomRigid(rng, 3.0).translation + Eigen::Vector3d(0, 0, 15));
    std::unique_ptr<ceres::CostFunction> cost(
        ReprojectionError::Create(X, {600.0, 200.0}, cam, 1.5));
    CheckTangentJacobian(*cost, {ToPoseBlock(cam_from_map)}, {7});
  }
}

TEST(PosePriorError, ZeroAtThePriorAndTangentJacobian) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d prior = test::RandomRigid(rng);
    const Matrix6d s = RandomSqrtInformation(rng);
    std::unique_ptr<ceres::CostFunction> cost(PosePriorError::Create(prior, s));
    const PoseBlock at = ToPoseBlock(prior);
    const double* params[] = {at.data()};
    double r[6];
    ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
    for (double v : r) EXPECT_NEAR(v, 0.0, 1e-12);
    CheckTangentJacobian(*cost, {ToPoseBlock(test::RandomRigid(rng, 0.3) * prior)}, {7});
  }
}

TEST(RelativePoseError, ZeroAtTheMeasurementAndTangentJacobian) {
  std::mt19937_64 rng(6);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d a = test::RandomRigid(rng), b = test::RandomRigid(rng);
    const Matrix6d s = RandomSqrtInformation(rng);
    std::unique_ptr<ceres::CostFunction> cost(RelativePoseError::Create(a.Inverse() * b, s));
    const PoseBlock pa = ToPoseBlock(a), pb = ToPoseBlock(b);
    const double* params[] = {pa.data(), pb.data()};
    double r[6];
    ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
    for (double v : r) EXPECT_NEAR(v, 0.0, 1e-9);
    CheckTangentJacobian(*cost, {ToPoseBlock(test::RandomRigid(rng, 0.3) * a), pb}, {7, 7});
  }
}

TEST(RelocalizationError, ZeroAtTheMeasurementBothBlockLayouts) {
  std::mt19937_64 rng(7);
  for (int i = 0; i < kTrials; ++i) {
    const Rigid3d map_from_body = test::RandomRigid(rng, 100.0);
    const Rigid3d body_from_cam = test::RandomRigid(rng, 2.0);
    RelocalizationMeasurement m;
    m.cam_from_map = (map_from_body * body_from_cam).Inverse();
    m.covariance = Matrix6d::Identity() * 0.01;
    std::unique_ptr<ceres::CostFunction> cost(RelocalizationError::Create(m, body_from_cam));
    std::unique_ptr<ceres::CostFunction> split(
        RelocalizationError::CreateForSplitBlocks(m, body_from_cam));
    const PoseBlock x = ToPoseBlock(map_from_body);
    const double* params[] = {x.data()};
    const double* split_params[] = {x.data(), x.data() + 4};
    double r[6], r_split[6];
    ASSERT_TRUE(cost->Evaluate(params, r, nullptr));
    ASSERT_TRUE(split->Evaluate(split_params, r_split, nullptr));
    for (int k = 0; k < 6; ++k) {
      EXPECT_NEAR(r[k], 0.0, 1e-7);
      EXPECT_NEAR(r_split[k], r[k], 1e-12);
    }
    // A 0.1 m shift of the camera along its own x axis is a residual of 0.1 / sigma there.
    m.cam_from_map.translation.x() += 0.1;
    std::unique_ptr<ceres::CostFunction> shifted(RelocalizationError::Create(m, body_from_cam));
    ASSERT_TRUE(shifted->Evaluate(params, r, nullptr));
    EXPECT_NEAR(r[3], -0.1 / 0.1, 1e-6);
    CheckTangentJacobian(*shifted, {ToPoseBlock(test::RandomRigid(rng, 0.2) * map_from_body)}, {7});
  }
}

TEST(SqrtInformation, WhitensAndRejectsBadCovariances) {
  std::mt19937_64 rng(8);
  const Matrix6d s = RandomSqrtInformation(rng);
  const Matrix6d cov = (s.transpose() * s).inverse();
  EXPECT_LT((SqrtInformation(cov).transpose() * SqrtInformation(cov) - cov.inverse()).norm(), 1e-6);
  Matrix6d bad = Matrix6d::Identity();
  bad(0, 0) = -1.0;
  EXPECT_THROW(SqrtInformation(bad), std::invalid_argument);
  bad = Matrix6d::Identity();
  bad(0, 1) = 0.5;  // not symmetric
  EXPECT_THROW(SqrtInformation(bad), std::invalid_argument);
}

}  // namespace
}  // namespace lhmap
