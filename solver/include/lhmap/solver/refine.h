// Heat-weighted 3D-2D pose refinement with a pose prior (docs/solver.md).
#pragma once

#include <string>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/core/projection.h"

namespace lhmap {

struct RefinerOptions {
  std::string loss = "cauchy";           // none | huber | cauchy | soft_l1 | tukey
  double loss_scale_px = 3.0;            // robust loss scale and inlier threshold, pixels
  int annealing_stages = 3;              // robust scale shrinks from the median residual to
                                         // loss_scale_px over this many solves (1: no annealing)
  int annealing_max_points = 1000;       // correspondences used by the stages before the last
  std::string weighting = "normalized";  // raw | normalized (mean 1) | top_k (k largest, weight 1)
  int top_k = 2000;                      // correspondences kept by weighting: top_k
  double prior_weight = 1.0;             // multiplies the prior's information
  double pixel_sigma_px = 1.0;           // pixel noise that whitens the reprojection residuals
  bool scale_covariance_by_residuals = false;  // multiply the covariance by the a-posteriori
                                               // variance factor 2*cost/(m - 6)
  int max_iterations = 50;                     // per annealing stage
  int min_correspondences = 6;
  int num_threads = 1;
  bool compute_covariance = true;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("loss", loss);
    v("loss_scale_px", loss_scale_px);
    v("annealing_stages", annealing_stages);
    v("annealing_max_points", annealing_max_points);
    v("weighting", weighting);
    v("top_k", top_k);
    v("prior_weight", prior_weight);
    v("pixel_sigma_px", pixel_sigma_px);
    v("scale_covariance_by_residuals", scale_covariance_by_residuals);
    v("max_iterations", max_iterations);
    v("min_correspondences", min_correspondences);
    v("num_threads", num_threads);
    v("compute_covariance", compute_covariance);
  }
  void Check() const;
};

/// One 3D-2D correspondence: a map point, the pixel it should project to, and a non-negative weight
/// (the network's heat).
struct Correspondence {
  Eigen::Vector3d point_in_map;
  Eigen::Vector2d target_px;
  double weight = 1.0;
};

/// A per-pixel flow (and heat) as planes of floats, row-major with `stride` floats per row, in the
/// pixels of the depth image it belongs to (the network's output; training's flow target).
struct FlowPlanes {
  const float* x = nullptr;
  const float* y = nullptr;
  const float* heat = nullptr;  // null: weight 1
  int stride = 0;
};

/// The flow as 3D-2D correspondences: every occupied pixel p of `depth` whose point is
/// `map_points[map_ids[depth.index(p)]]` gives that point -> p + flow(p), weighted by
/// max(0, heat(p)) (1 without heat). Non-finite flows and flows longer than `max_flow_px` are
/// dropped. With `max_correspondences` > 0 they are then thinned as ThinOutEvenly thins them
/// (below; only the kept ones are built). `out` is cleared first. Missing planes or a stride
/// below the image's width throw std::invalid_argument.
void FlowCorrespondences(const DepthImage& depth, const std::vector<Eigen::Vector3f>& map_points,
                         const std::vector<uint32_t>& map_ids, const FlowPlanes& flow,
                         double max_flow_px, std::vector<Correspondence>* out,
                         int max_correspondences = 0);

/// Keeps every k-th element, k = ceil(size / max), when there are more than `max` (0: all): an
/// even thinning in the vector's order (the localizer's correspondences and the edge points in the
/// image's row-major order).
template <typename T>
void ThinOutEvenly(int max, std::vector<T>* all) {
  if (max <= 0 || static_cast<int>(all->size()) <= max) return;
  const size_t stride = (all->size() + max - 1) / max;
  size_t kept = 0;
  for (size_t i = 0; i < all->size(); i += stride) (*all)[kept++] = (*all)[i];
  all->resize(kept);
}

/// A Gaussian prior on cam_from_map in the tangent convention of pose_manifold.h. A zero
/// sqrt_information means no prior.
struct PosePrior {
  Rigid3d cam_from_map;
  Matrix6d sqrt_information = Matrix6d::Zero();
};

struct RefinementSummary {
  bool success = false;
  bool converged = false;     // the last stage ended by Ceres' convergence tests
  int iterations = 0;         // over all annealing stages
  double initial_cost = 0.0;  // at the start, with the final robust scale (infinite where a
                              // point that takes part lies behind the camera there)
  double final_cost = 0.0;
  int num_correspondences = 0;  // used in the solve (finite, in front, weight > 0)
  int num_inliers = 0;          // reprojection error < loss_scale_px at the solution
  double solve_time_s = 0.0;
  std::string reason;  // why success is false; Ceres' report otherwise
};

/// Refines cam_from_map (in: initial estimate, out: solution) so that every point projects onto its
/// target, robustly and weighted, together with the prior. `covariance` (may be null) receives the
/// 6x6 covariance in the tangent convention of pose_manifold.h. Bad numbers or too few
/// correspondences give success = false with the reason; invalid options throw
/// std::invalid_argument.
RefinementSummary RefinePose(const RefinerOptions& options, const PinholeCamera& camera,
                             const std::vector<Correspondence>& correspondences,
                             const PosePrior& prior, Rigid3d* cam_from_map, Matrix6d* covariance);

/// The weights RefinePose uses for `weighting` (exposed for tests and the localizer).
std::vector<double> ComputeWeights(const RefinerOptions& options, const std::vector<double>& heat);

}  // namespace lhmap
