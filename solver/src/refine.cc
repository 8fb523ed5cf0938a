#include "lhmap/solver/refine.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <stdexcept>
#include <string>

#include "lhmap/core/config.h"
#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"

namespace lhmap {
namespace {

ceres::LossFunction* NewRobustLoss(const std::string& name, double scale) {
  if (name == "huber") return new ceres::HuberLoss(scale);
  if (name == "cauchy") return new ceres::CauchyLoss(scale);
  if (name == "soft_l1") return new ceres::SoftLOneLoss(scale);
  if (name == "tukey") return new ceres::TukeyLoss(scale);
  return nullptr;  // "none": plain least squares
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  auto mid = values.begin() + values.size() / 2;
  std::nth_element(values.begin(), mid, values.end());
  return *mid;
}

// Reprojection errors in pixels at one pose (infinite behind the camera), with the pose's rotation
// as a matrix: the refinement computes them for every correspondence before and after its solve,
// and which points lie in front at each stage's start.
class ReprojectionErrors {
 public:
  ReprojectionErrors(const PinholeCamera& camera, const Rigid3d& cam_from_map)
      : camera_(camera),
        rotation_(cam_from_map.rotation.toRotationMatrix()),
        translation_(cam_from_map.translation) {}

  double Px(const Correspondence& c) const {
    const Eigen::Vector3d p = rotation_ * c.point_in_map + translation_;
    if (p.z() < kMinPointDepthM) return std::numeric_limits<double>::infinity();
    return (camera_.Project(p) - c.target_px).norm();
  }

  // In front of the camera: what ReprojectionError can evaluate.
  bool InFront(const Correspondence& c) const {
    return rotation_.row(2).dot(c.point_in_map) + translation_.z() >= kMinPointDepthM;
  }

 private:
  const PinholeCamera& camera_;
  Eigen::Matrix3d rotation_;
  Eigen::Vector3d translation_;
};

// The cost 1/2 sum |r|^2 of `problem`'s residual blocks (none has a loss function: the robust
// loss is inside the reduced reprojection cost) at the pose `block`; what Problem::Evaluate gives,
// without the evaluator it builds for each call.
double ProblemCost(const ceres::Problem& problem, const PoseBlock& block) {
  std::vector<ceres::ResidualBlockId> ids;
  problem.GetResidualBlocks(&ids);
  const double* parameters[] = {block.data()};
  double cost = 0.0;
  for (ceres::ResidualBlockId id : ids) {
    const ceres::CostFunction* f = problem.GetCostFunctionForResidualBlock(id);
    std::vector<double> r(static_cast<size_t>(f->num_residuals()));
    if (!f->Evaluate(parameters, r.data(), nullptr)) return std::numeric_limits<double>::infinity();
    for (double x : r) cost += 0.5 * x * x;
  }
  return cost;
}

RefinementSummary Fail(const std::string& reason) {
  RefinementSummary s;
  s.success = false;
  s.reason = reason;
  return s;
}

}  // namespace

void RefinerOptions::Check() const {
  CheckOneOf("loss", loss, {"none", "huber", "cauchy", "soft_l1", "tukey"});
  CheckPositive("loss_scale_px", loss_scale_px);
  CheckInRange("annealing_stages", annealing_stages, 1, 10);
  CheckInRange("annealing_max_points", annealing_max_points, 10, 1e9);
  CheckOneOf("weighting", weighting, {"raw", "normalized", "top_k"});
  CheckInRange("top_k", top_k, 1, 1e9);
  CheckInRange("prior_weight", prior_weight, 0.0, 1e12);
  CheckPositive("pixel_sigma_px", pixel_sigma_px);
  CheckInRange("max_iterations", max_iterations, 1, 10000);
  CheckInRange("min_correspondences", min_correspondences, 0, 1e9);
  CheckInRange("num_threads", num_threads, 1, 256);
}

std::vector<double> ComputeWeights(const RefinerOptions& options, const std::vector<double>& heat) {
  std::vector<double> w(heat);
  if (w.empty()) return w;
  if (options.weighting == "normalized") {
    const double mean = std::accumulate(w.begin(), w.end(), 0.0) / static_cast<double>(w.size());
    if (mean > 0.0)
      for (double& x : w) x /= mean;
  } else if (options.weighting == "top_k") {
    const size_t k = std::min<size_t>(static_cast<size_t>(options.top_k), w.size());
    std::vector<size_t> order(w.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(),
                     [&](size_t a, size_t b) { return heat[a] > heat[b]; });
    std::fill(w.begin(), w.end(), 0.0);
    for (size_t i = 0; i < k; ++i) w[order[i]] = heat[order[i]] > 0.0 ? 1.0 : 0.0;
  }
  return w;
}

RefinementSummary RefinePose(const RefinerOptions& options, const PinholeCamera& camera,
                             const std::vector<Correspondence>& correspondences,
                             const PosePrior& prior, Rigid3d* cam_from_map, Matrix6d* covariance) {
  options.Check();
  const auto start_time = std::chrono::steady_clock::now();
  if (!IsFinite(*cam_from_map)) return Fail("the initial cam_from_map is not finite");
  if (!IsFinite(prior.cam_from_map) || !prior.sqrt_information.allFinite()) {
    return Fail("the prior is not finite");
  }
  std::vector<double> heat(correspondences.size());
  for (size_t i = 0; i < correspondences.size(); ++i) {
    const Correspondence& c = correspondences[i];
    if (!c.point_in_map.allFinite() || !c.target_px.allFinite() || !std::isfinite(c.weight)) {
      return Fail("correspondence " + std::to_string(i) + " has a NaN or infinite value");
    }
    if (c.weight < 0.0) {
      return Fail("correspondence " + std::to_string(i) + " has a negative weight");
    }
    heat[i] = c.weight;
  }
  const std::vector<double> weights = ComputeWeights(options, heat);

  // Keep the correspondences that can take part: positive weight, in front of the camera at the
  // initial estimate (the behind-the-camera rule of ReprojectionError; a finite error), with their
  // whitened initial errors for the robust scale schedule below.
  const ReprojectionErrors errors_at_start(camera, *cam_from_map);
  std::vector<size_t> used;
  std::vector<double> initial_errors;
  used.reserve(correspondences.size());
  initial_errors.reserve(correspondences.size());
  for (size_t i = 0; i < correspondences.size(); ++i) {
    if (weights[i] <= 0.0) continue;
    const double error_px = errors_at_start.Px(correspondences[i]);
    if (!std::isfinite(error_px)) continue;
    used.push_back(i);
    initial_errors.push_back(error_px / options.pixel_sigma_px);
  }
  if (static_cast<int>(used.size()) < options.min_correspondences) {
    RefinementSummary s = Fail("too few correspondences: " + std::to_string(used.size()) +
                               " usable (finite, weight > 0, in front of the camera), need " +
                               std::to_string(options.min_correspondences));
    s.num_correspondences = static_cast<int>(used.size());
    return s;
  }

  PoseBlock block = ToPoseBlock(*cam_from_map);
  const bool robust_loss = options.loss != "none";
  const bool has_prior = options.prior_weight > 0.0 && !prior.sqrt_information.isZero();
  std::unique_ptr<ceres::LossFunction> robust;
  // A problem over a subset of the used correspondences: every reprojection residual in one block
  // (reprojection_normal_cost.h), the robust loss in pixels, the weights on each point's cost,
  // and the prior.
  auto make_problem = [&](const std::vector<size_t>& subset) {
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> targets;
    std::vector<double> subset_weights;
    points.reserve(subset.size());
    targets.reserve(subset.size());
    subset_weights.reserve(subset.size());
    for (size_t i : subset) {
      points.push_back(correspondences[i].point_in_map);
      targets.push_back(correspondences[i].target_px);
      subset_weights.push_back(weights[i]);
    }
    auto* reprojection =
        new ReprojectionNormalCost(camera, options.pixel_sigma_px, std::move(points),
                                   std::move(targets), std::move(subset_weights));
    reprojection->set_loss(robust.get());
    auto problem = std::make_unique<ceres::Problem>();
    problem->AddResidualBlock(reprojection, nullptr, block.data());
    if (has_prior) {
      problem->AddResidualBlock(
          PosePriorError::Create(prior.cam_from_map,
                                 std::sqrt(options.prior_weight) * prior.sqrt_information),
          nullptr, block.data());
    }
    problem->SetManifold(block.data(), NewPoseManifold());
    return problem;
  };

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;

  // Robust scale schedule: from the median initial residual (whitened) down to loss_scale_px, so
  // that a start far from the solution still sees every inlier (graduated robustness). The early,
  // coarse stages run on an evenly spread subset of at most annealing_max_points.
  const double final_scale = options.loss_scale_px / options.pixel_sigma_px;
  const double first_scale = std::max(final_scale, Median(initial_errors));
  const int stages = robust_loss ? options.annealing_stages : 1;
  std::vector<size_t> coarse;
  const size_t stride =
      (used.size() + options.annealing_max_points - 1) / options.annealing_max_points;
  for (size_t k = 0; k < used.size(); k += std::max<size_t>(1, stride)) coarse.push_back(used[k]);

  RefinementSummary summary;
  ceres::Solver::Summary ceres_summary;
  std::unique_ptr<ceres::Problem> problem;
  for (int stage = 0; stage < stages; ++stage) {
    const bool last = stage == stages - 1;
    const double t = stages == 1 ? 1.0 : static_cast<double>(stage) / (stages - 1);
    const double scale = first_scale * std::pow(final_scale / first_scale, t);
    if (robust_loss) robust.reset(NewRobustLoss(options.loss, scale));
    // A stage starts where the last one ended: the points that one did not see and that it put
    // behind the camera leave (their residual cannot be evaluated there).
    if (stage > 0) {
      const ReprojectionErrors at_stage_start(camera, FromPoseBlock(block.data()));
      auto drop_behind = [&](std::vector<size_t>* ids) {
        ids->erase(
            std::remove_if(ids->begin(), ids->end(),
                           [&](size_t i) { return !at_stage_start.InFront(correspondences[i]); }),
            ids->end());
      };
      drop_behind(&used);
      drop_behind(&coarse);
      if (static_cast<int>(used.size()) < options.min_correspondences) {
        RefinementSummary s = Fail("too few correspondences in front of the camera after stage " +
                                   std::to_string(stage) + ": " + std::to_string(used.size()) +
                                   ", need " + std::to_string(options.min_correspondences));
        s.num_correspondences = static_cast<int>(used.size());
        return s;
      }
    }
    problem = make_problem(last || coarse.empty() ? used : coarse);
    if (last) {
      // The initial cost at the final robust scale, so that initial and final cost compare.
      summary.initial_cost = ProblemCost(*problem, ToPoseBlock(*cam_from_map));
    }
    ceres::Solve(solver_options, problem.get(), &ceres_summary);
    summary.iterations += static_cast<int>(ceres_summary.iterations.size()) - 1;
    if (!ceres_summary.IsSolutionUsable()) {
      RefinementSummary s = Fail("Ceres failed: " + ceres_summary.message);
      s.num_correspondences = static_cast<int>(used.size());
      return s;
    }
  }
  summary.final_cost = ceres_summary.final_cost;
  summary.converged = ceres_summary.termination_type == ceres::CONVERGENCE;
  summary.num_correspondences = static_cast<int>(used.size());
  const Rigid3d solution = FromPoseBlock(block.data());
  const ReprojectionErrors errors_at_solution(camera, solution);
  for (size_t i : used) {
    if (errors_at_solution.Px(correspondences[i]) < options.loss_scale_px) ++summary.num_inliers;
  }

  if (covariance != nullptr && options.compute_covariance) {
    ceres::Covariance::Options cov_options;
    cov_options.algorithm_type = ceres::DENSE_SVD;
    cov_options.null_space_rank = 0;  // rank deficiency is a failure, not a pseudo-inverse
    cov_options.num_threads = options.num_threads;
    ceres::Covariance cov(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks = {{block.data(), block.data()}};
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> c;
    if (!cov.Compute(blocks, problem.get()) ||
        !cov.GetCovarianceMatrixInTangentSpace({block.data()}, c.data()) || !c.allFinite()) {
      RefinementSummary s = Fail(
          "degenerate geometry: the pose is not constrained by the correspondences and the prior "
          "(rank-deficient covariance)");
      s.num_correspondences = summary.num_correspondences;
      return s;
    }
    *covariance = c;
    if (options.scale_covariance_by_residuals) {
      const int dof = 2 * summary.num_correspondences - 6;
      if (dof > 0) *covariance *= 2.0 * summary.final_cost / dof;
    }
  }

  *cam_from_map = solution;
  summary.success = true;
  summary.reason = ceres_summary.message;
  summary.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_time).count();
  return summary;
}

void FlowCorrespondences(const DepthImage& depth, const std::vector<Eigen::Vector3f>& map_points,
                         const std::vector<uint32_t>& map_ids, const FlowPlanes& flow,
                         double max_flow_px, std::vector<Correspondence>* out,
                         int max_correspondences) {
  if (flow.x == nullptr || flow.y == nullptr || flow.stride < depth.depth_m.cols) {
    throw std::invalid_argument("FlowCorrespondences: the flow planes are missing or narrower (" +
                                std::to_string(flow.stride) + ") than the depth image (" +
                                std::to_string(depth.depth_m.cols) + ")");
  }
  out->clear();
  // The occupied pixels whose flow is kept, thinned evenly (ThinOutEvenly), then the
  // correspondences of those left.
  thread_local std::vector<uint32_t> kept;
  kept.clear();
  for (size_t i = 0; i < depth.occupied.size(); ++i) {
    const cv::Point& px = depth.occupied[i];
    const size_t k = static_cast<size_t>(px.y) * flow.stride + px.x;
    const double dx = flow.x[k], dy = flow.y[k];
    if (!std::isfinite(dx) || !std::isfinite(dy) || std::hypot(dx, dy) > max_flow_px) continue;
    kept.push_back(static_cast<uint32_t>(i));
  }
  ThinOutEvenly(max_correspondences, &kept);
  out->reserve(kept.size());
  for (uint32_t i : kept) {
    const cv::Point& px = depth.occupied[i];
    const size_t k = static_cast<size_t>(px.y) * flow.stride + px.x;
    Correspondence c;
    c.point_in_map = map_points[map_ids[depth.index.at<int32_t>(px)]].cast<double>();
    const double dx = flow.x[k], dy = flow.y[k];
    c.target_px = Eigen::Vector2d(px.x + dx, px.y + dy);
    c.weight = flow.heat != nullptr ? std::max(0.0f, flow.heat[k]) : 1.0;
    out->push_back(c);
  }
}

}  // namespace lhmap
