// Google Benchmark: one Levenberg-Marquardt solve over 5000 robust, weighted reprojection residuals
// (start 0.3 m / 1 deg off, Cauchy 3 px), as one autodiff ReprojectionError block per point (the
// reference formulation) against the 7-residual ReprojectionNormalCost that RefinePose uses.
#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"
#include "lhmap/solver/synthetic.h"

namespace lhmap {
namespace {

struct Fixture {
  SyntheticProblem problem;
  Rigid3d start;
  Fixture() {
    std::mt19937_64 rng(1);
    problem = MakeSyntheticProblem(rng, 5000, 2.0, 0.2);
    start = PerturbPose(rng, problem.gt_cam_from_map, 0.3, 1.0);
  }
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

ceres::Solver::Options SolverOptions() {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  o.logging_type = ceres::SILENT;
  return o;
}

void BM_PerPointAutodiffBlocks(benchmark::State& state) {
  const Fixture& f = GetFixture();
  for (auto _ : state) {
    PoseBlock x = ToPoseBlock(f.start);
    ceres::Problem problem;
    for (const auto& c : f.problem.correspondences) {
      problem.AddResidualBlock(
          ReprojectionError::Create(c.point_in_map, c.target_px, f.problem.camera, 1.0),
          new ceres::CauchyLoss(3.0), x.data());
    }
    problem.SetManifold(x.data(), NewPoseManifold());
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(), &problem, &summary);
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_PerPointAutodiffBlocks)->Unit(benchmark::kMillisecond);

void BM_ReprojectionNormalCost(benchmark::State& state) {
  const Fixture& f = GetFixture();
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> targets;
  for (const auto& c : f.problem.correspondences) {
    points.push_back(c.point_in_map);
    targets.push_back(c.target_px);
  }
  ceres::CauchyLoss loss(3.0);
  for (auto _ : state) {
    PoseBlock x = ToPoseBlock(f.start);
    ceres::Problem problem;
    auto* cost = new ReprojectionNormalCost(f.problem.camera, 1.0, points, targets,
                                            std::vector<double>(points.size(), 1.0));
    cost->set_loss(&loss);
    problem.AddResidualBlock(cost, nullptr, x.data());
    problem.SetManifold(x.data(), NewPoseManifold());
    ceres::Solver::Summary summary;
    ceres::Solve(SolverOptions(), &problem, &summary);
    benchmark::DoNotOptimize(x);
  }
}
BENCHMARK(BM_ReprojectionNormalCost)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lhmap

BENCHMARK_MAIN();
