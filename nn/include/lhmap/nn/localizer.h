// The online localizer (docs/localizer.md): per pass, crop and project the LHMap at the current
// estimate, run PoseNet (MLP pose, per-pixel flow and heat), turn flow and heat into weighted
// 3D-2D correspondences and refine them in Ceres with the MLP pose as prior. No file I/O and no
// LibTorch types in this header.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"
#include "lhmap/nn/pose_net_options.h"
#include "lhmap/nn/runtime.h"
#include "lhmap/solver/edge_align.h"
#include "lhmap/solver/refine.h"

namespace lhmap::nn {

/// YAML section `localizer`; the crop, projection, refiner and edge_alignment options come from the
/// sections of those names (crop and projection must match what the network was trained with: the
/// defaults).
struct LocalizerOptions {
  std::string mode = "hybrid";  // mlp: the network's pose only | ceres: flow + heat correspondences
                                // without the MLP prior | hybrid: both
  int passes = 3;
  int first_solver_pass = 1;  // ceres / hybrid: earlier passes take the network's pose alone
                              // (the last pass always solves)
  /// PoseNet checkpoints: one shared by all passes, or one per pass.
  std::vector<std::string> models = {"models/posenet_cpu.ckpt"};
  /// The `match` decoder's 1/8 reach in cells per pass at inference: empty keeps the network's
  /// (`network.match_displacement`), one value serves every pass, else one per pass.
  std::vector<int> match_displacement;
  /// The first this many passes start the 1/8 match at the network's 1/16 matching level's flow
  /// (network.match_coarse_displacement > 0), for displacements beyond the 1/8 level's reach.
  int coarse_passes = 1;
  /// When pass 1 solves and its solve lies more than two_hypotheses_min_distance_m from its MLP
  /// pose: pass 2 runs from both, and the start whose pass-2 solve agrees with the larger share
  /// of its correspondences goes on (a solve that locked onto a wrong match, e.g. the next of a
  /// row of trees, loses to the MLP pose). Nearer, the solve goes on alone.
  bool two_hypotheses = true;
  double two_hypotheses_min_distance_m = 1.5;
  double resize_scale = 0.5;     // image and intrinsics before the network (the training value)
  double prior_sigma_t_m = 0.3;  // the MLP pose as a prior: standard deviation per axis
  double prior_sigma_r_deg = 1.0;
  bool use_heat = true;            // weight correspondences by the network's per-pixel heat
  double max_flow_px = 200.0;      // correspondences whose flow is longer are dropped
  int max_correspondences = 4000;  // more: every k-th is kept, evenly over the image (0: all)
  int min_projected_points = 100;  // fewer projected map points: the pass fails
  double max_pass_step_m = 5.0;    // a solve that moves the estimate further is dropped for the
                                   // MLP pose; a pass that does fails (divergence)
  double min_inlier_ratio = 0.05;  // final solve: inliers / correspondences below this -> flagged
  CropOptions crop;
  ProjectionOptions projection;
  RefinerOptions refiner;
  /// After the last pass's solve (ceres / hybrid): the estimate aligned to the image's edges
  /// (solver/edge_align.h), counted in that pass's pose and solver time.
  EdgeAlignOptions edge_alignment;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("mode", mode);
    v("passes", passes);
    v("first_solver_pass", first_solver_pass);
    v("models", models);
    v("match_displacement", match_displacement);
    v("coarse_passes", coarse_passes);
    v("two_hypotheses", two_hypotheses);
    v("two_hypotheses_min_distance_m", two_hypotheses_min_distance_m);
    v("resize_scale", resize_scale);
    v("prior_sigma_t_m", prior_sigma_t_m);
    v("prior_sigma_r_deg", prior_sigma_r_deg);
    v("use_heat", use_heat);
    v("max_flow_px", max_flow_px);
    v("max_correspondences", max_correspondences);
    v("min_projected_points", min_projected_points);
    v("max_pass_step_m", max_pass_step_m);
    v("min_inlier_ratio", min_inlier_ratio);
  }
  void Check() const;
};

/// Seconds spent in one pass, by stage.
struct StageTimes {
  double preprocess_s = 0.0;  // crop + projection + network input
  double network_s = 0.0;
  double solver_s = 0.0;
  double total() const { return preprocess_s + network_s + solver_s; }
};

struct PassResult {
  Rigid3d cam_from_map;      // the estimate after this pass
  Rigid3d mlp_cam_from_map;  // the network's pose alone (its correction applied to the input)
  int projected_points = 0;
  int correspondences = 0;
  int inliers = 0;
  bool solver_used = false;  // false in mode mlp or when the solve failed (the MLP pose is kept)
  /// The solve moved the estimate further than max_pass_step_m while the MLP pose did not: the
  /// solve was dropped and the MLP pose kept (solver_used false).
  bool solve_ran_off = false;
  int hypotheses = 1;  // starts this pass ran from (2: localizer.two_hypotheses' pass 2)
  bool took_mlp_hypothesis = false;  // of 2: the previous pass's MLP pose won (else its solve)
  /// The last pass with edge_alignment enabled: whether the alignment ran (after a solve) and
  /// moved the estimate (else the solve's pose is kept), its edge points, and the pose before it.
  bool edge_alignment_ran = false;
  bool edge_aligned = false;
  int edge_points = 0;
  double edge_alignment_s = 0.0;  // counted in times.solver_s
  Rigid3d before_edge_alignment;
  StageTimes times;  // both starts' time with 2
};

/// Why a localization is not successful. kNoMap and kBadPrior mean the input cannot be localized
/// (no map near the prior, a non-finite prior); the others are quality flags on a result.
enum class LocalizationStatus { kOk, kNoMap, kBadPrior, kDiverged, kSolveFailed, kLowInliers };

struct LocalizationResult {
  bool success = false;
  LocalizationStatus status = LocalizationStatus::kOk;
  std::string reason;  // why success is false, or "" on success
  Rigid3d cam_from_map;
  /// 6x6 covariance in the tangent of docs/conventions.md ([rotation rad, translation m], a left
  /// increment); from Ceres for ceres/hybrid, the prior's for mlp.
  Matrix6d covariance = Matrix6d::Zero();
  std::vector<PassResult> passes;
  StageTimes times;  // all passes
};

/// Thread-compatible (one Localize at a time per instance).
class Localizer {
 public:
  /// `lhmap`: the map the localizer projects (an LHMap or a full voxel map), in the map frame.
  /// `cam_from_velo`: the rig's extrinsics (the crop box is defined in the LiDAR frame). Loads the
  /// checkpoints named in options.models (throws lhmap::FileError naming a bad one).
  Localizer(const LocalizerOptions& options, const PoseNetOptions& network,
            const TorchRuntimeOptions& runtime, PointMap lhmap, const Rigid3d& cam_from_velo);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// `image_bgr`: CV_8UC3 of `camera`'s size (throws std::invalid_argument otherwise).
  /// `cam_from_map_prior`: the rough pose to start from.
  LocalizationResult Localize(const cv::Mat& image_bgr, const PinholeCamera& camera,
                              const Rigid3d& cam_from_map_prior);

  const LocalizerOptions& options() const;
  size_t map_size() const;
  /// The networks loaded: one per distinct checkpoint in options.models.
  size_t network_count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lhmap::nn
