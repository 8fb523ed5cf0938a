// The online localizer (docs/localizer.md): per pass, crop and project the LHMap at the current
// estimate, run the pose network (MLP pose, per-pixel flow and heat), turn flow and heat into
// weighted 3D-2D correspondences and refine them in Ceres with the MLP pose as prior; after the
// last pass, align the estimate to the image's edges and (section `ground`) set its height, pitch
// and roll from the road below it in the map. The network is seen only through
// lhmap/core/pose_network.h: no LibTorch types and no file I/O here.
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/pose_network.h"
#include "lhmap/core/projection.h"
#include "lhmap/pipeline/forward_search.h"
#include "lhmap/pipeline/ground.h"
#include "lhmap/solver/edge_align.h"
#include "lhmap/solver/refine.h"

namespace lhmap::pipeline {

/// What a pass solves with (config key `localizer.mode`, by name).
enum class LocalizerMode {
  kMlp,     // "mlp": the network's pose only
  kCeres,   // "ceres": flow + heat correspondences, without the MLP prior
  kHybrid,  // "hybrid": both
};
inline constexpr std::array<std::pair<LocalizerMode, const char*>, 3> EnumNames(LocalizerMode) {
  return {{{LocalizerMode::kMlp, "mlp"},
           {LocalizerMode::kCeres, "ceres"},
           {LocalizerMode::kHybrid, "hybrid"}}};
}

/// YAML section `localizer`; the crop, projection, refiner, edge_alignment, forward_search and
/// ground options come from the sections of those names (crop and projection must match what the
/// network was trained with: the defaults). LoadLocalizerSections (localizer_config.h) reads all
/// seven.
struct LocalizerOptions {
  LocalizerMode mode = LocalizerMode::kHybrid;
  int passes = 3;
  int first_solver_pass = 1;  // ceres / hybrid: earlier passes take the network's pose alone
                              // (the last pass always solves)
  /// Network checkpoints: one shared by all passes, or one per pass.
  std::vector<std::string> models = {"models/posenet_cpu.ckpt"};
  /// The matching reach per pass at inference (PoseQuery::match_displacement): empty keeps the
  /// network's, one value serves every pass, else one per pass.
  std::vector<int> match_displacement;
  /// The first this many passes start the match at the network's coarse matching level's flow
  /// (PoseQuery::from_coarse), for displacements beyond the finer levels' reach.
  int coarse_passes = 1;
  /// The first this many passes ask for the flow without the network's finest matching level
  /// (PoseQuery::fine_level false: the 1/8 level's flow, less work); 0: every pass has it.
  int unrefined_passes = 0;
  /// When pass 1 solves and its solve lies more than two_hypotheses_min_distance_m from its MLP
  /// pose: pass 2 runs from both, and the start whose pass-2 solve agrees with the larger share
  /// of its correspondences goes on (a solve that locked onto a wrong match, e.g. the next of a
  /// row of trees, loses to the MLP pose). Nearer, the solve goes on alone.
  bool two_hypotheses = true;
  double two_hypotheses_min_distance_m = 1.5;
  double resize_scale = 0.5;     // image and intrinsics before the network (the training value)
  double prior_sigma_t_m = 0.3;  // the MLP pose as a prior: standard deviation per axis
  double prior_sigma_r_deg = 1.0;
  /// The last solve's covariance is multiplied by this before it is reported (and before the
  /// forward share's and the ground step's parts join it). The solve takes each pixel's error as
  /// independent; the network's flow errors are not (they are correlated across the image), so
  /// Ceres' covariance claims far more than the estimate holds. Chosen on validation data so that
  /// the flagged frames' median NEES is the consistent 5.35 (statistics.h; docs/localizer.md,
  /// "Covariance"): 20 on the simulated validation sequence (the default), larger on real frames
  /// (configs/localize_kitti*.yaml). 1: Ceres' covariance as it is.
  double covariance_scale = 20.0;
  bool use_heat = true;            // weight correspondences by the network's per-pixel heat
  double max_flow_px = 200.0;      // correspondences whose flow is longer are dropped
  int max_correspondences = 4000;  // more: every k-th is kept, evenly over the image (0: all)
  int min_projected_points = 100;  // fewer projected map points: the pass fails
  double max_pass_step_m = 5.0;    // a solve that moves the estimate further is dropped for the
                                   // MLP pose; a pass that does fails (divergence)
  double min_inlier_ratio = 0.05;  // final solve: inliers / correspondences below this -> flagged
  /// A pass whose solve agrees with fewer than min_inlier_ratio of its correspondences keeps the
  /// pose it started from instead of the solve's (PassResult::held), so that a pass the flow
  /// cannot support does not move the estimate. Off by default (the simulated sequences' setting);
  /// on in configs/eval/kitti.yaml (docs/real_frames.md).
  bool hold_low_inlier_passes = false;
  /// With hold_low_inlier_passes: such a pass takes its MLP pose (the network's direct pose)
  /// instead of its start, for a network whose pose is better than its flow (docs/real_frames.md).
  bool held_pass_takes_mlp = false;
  /// With hold_low_inlier_passes and without held_pass_takes_mlp: a held pass moves from its
  /// start this share of the way to its MLP pose, the camera centre by held_pass_mlp_share_t and
  /// the orientation (slerp) by held_pass_mlp_share_r, each in [0, 1] (0: it keeps its start; 1:
  /// the MLP pose's); for a start better than the network's pose in one and worse in the other,
  /// as a tracking prior on real frames (configs/eval/kitti_tracking.yaml, docs/real_frames.md).
  double held_pass_mlp_share_t = 0.0;
  double held_pass_mlp_share_r = 0.0;
  /// A pass that takes its solve moves the camera centre along the start's forward (optical) axis
  /// by this share of the solve's move (1: the solve as it is; 0: the start's position along the
  /// axis, the solve's across it and its orientation), for flow whose forward component is worse
  /// than the start's (configs/eval/kitti_tracking.yaml, docs/real_frames.md). The reported
  /// covariance follows: along that axis it takes 1 - share of prior_sigma_t_m for the start's.
  double solve_forward_share = 1.0;
  /// With hold_low_inlier_passes and without held_pass_takes_mlp: a held pass also moves its
  /// camera centre by this share of its solve's move across the start's forward axis (0: none),
  /// for flow whose solve fails the inlier check but still knows that direction better than the
  /// start (configs/eval/kitti_tracking.yaml, docs/real_frames.md).
  double held_pass_solve_share_across = 0.0;
  /// > 0: the success flag also needs the final estimate within this distance of the prior it
  /// started from (status kFarFromPrior otherwise): for a tracking prior, the prior's own bound
  /// (e.g. sqrt(3) x its per-axis bound), so that an estimate the prior rules out is not flagged
  /// good (configs/eval/kitti_tracking.yaml, docs/real_frames.md). 0: no such check.
  double flag_max_distance_from_prior_m = 0.0;
  CropOptions crop;
  ProjectionOptions projection;
  RefinerOptions refiner;
  /// After the last pass's solve (ceres / hybrid): the estimate aligned to the image's edges
  /// (solver/edge_align.h), counted in that pass's pose and solver time.
  EdgeAlignOptions edge_alignment;
  /// Before one pass: the estimate moved along the camera's forward axis to where the network's
  /// flow is smallest (forward_search.h; off by default).
  ForwardSearchOptions forward_search;
  /// After passes (ground.after_every_pass) and after the last: the estimate's height, pitch and
  /// roll set from the road below it in the map (ground.h; off by default).
  GroundOptions ground;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("mode", mode);
    v("passes", passes);
    v("first_solver_pass", first_solver_pass);
    v("models", models);
    v("match_displacement", match_displacement);
    v("coarse_passes", coarse_passes);
    v("unrefined_passes", unrefined_passes);
    v("two_hypotheses", two_hypotheses);
    v("two_hypotheses_min_distance_m", two_hypotheses_min_distance_m);
    v("resize_scale", resize_scale);
    v("prior_sigma_t_m", prior_sigma_t_m);
    v("prior_sigma_r_deg", prior_sigma_r_deg);
    v("covariance_scale", covariance_scale);
    v("use_heat", use_heat);
    v("max_flow_px", max_flow_px);
    v("max_correspondences", max_correspondences);
    v("min_projected_points", min_projected_points);
    v("max_pass_step_m", max_pass_step_m);
    v("min_inlier_ratio", min_inlier_ratio);
    v("hold_low_inlier_passes", hold_low_inlier_passes);
    v("held_pass_takes_mlp", held_pass_takes_mlp);
    v("held_pass_mlp_share_t", held_pass_mlp_share_t);
    v("held_pass_mlp_share_r", held_pass_mlp_share_r);
    v("solve_forward_share", solve_forward_share);
    v("held_pass_solve_share_across", held_pass_solve_share_across);
    v("flag_max_distance_from_prior_m", flag_max_distance_from_prior_m);
  }
  void Check() const;
};

/// Seconds spent in one pass, by stage.
struct StageTimes {
  double preprocess_s = 0.0;  // crop + projection + network input
  double network_s = 0.0;
  double solver_s = 0.0;
  double total() const { return preprocess_s + network_s + solver_s; }
  StageTimes& operator+=(const StageTimes& o) {
    preprocess_s += o.preprocess_s;
    network_s += o.network_s;
    solver_s += o.solver_s;
    return *this;
  }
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
  /// localizer.hold_low_inlier_passes: the solve agreed with too few of its correspondences and
  /// the pass kept its start pose, or with held_pass_takes_mlp took its MLP pose (solver_used
  /// stays true: the solve ran, its counts are kept).
  bool held = false;
  int hypotheses = 1;  // starts this pass ran from (2: localizer.two_hypotheses' pass 2)
  bool took_mlp_hypothesis = false;  // of 2: the previous pass's MLP pose won (else its solve)
  // forward_search.before_pass: the pass started from the estimate moved forward_shift_m along
  // the camera's forward axis (its scan's time is in `times`; where the pass also ran from a
  // second start, two_hypotheses, only the estimate's start was moved).
  bool forward_searched = false;
  double forward_shift_m = 0.0;
  bool forward_at_end = false;  // the pick is the scan's first or last offset (AtEndOfScan)
  /// The last pass with edge_alignment enabled: whether the alignment ran (after a solve) and
  /// moved the estimate (else the solve's pose is kept), its edge points, and the pose before it.
  bool edge_alignment_ran = false;
  bool edge_aligned = false;
  int edge_points = 0;
  double edge_alignment_s = 0.0;  // counted in times.solver_s
  Rigid3d before_edge_alignment;
  /// ground.enabled, after this pass: whether a road plane was found (then the estimate was snapped
  /// to it and cam_from_map is the snapped pose), its inliers, and the pose before the snap.
  bool ground_ran = false;
  bool ground_snapped = false;
  int ground_inliers = 0;
  Rigid3d before_ground;
  StageTimes times;  // both starts' time with 2
};

/// Why a localization is not successful. kNoMap and kBadPrior mean the input cannot be localized
/// (no map near the prior, a non-finite prior); the others are quality flags on a result.
enum class LocalizationStatus {
  kOk,
  kNoMap,
  kBadPrior,
  kDiverged,
  kSolveFailed,
  kLowInliers,
  kFarFromPrior,        // LocalizerOptions::flag_max_distance_from_prior_m
  kForwardSearchAtEnd,  // ForwardSearchOptions::unflag_at_range_end
};
/// The names a status has in files (EnumToString: the covariances CSV).
inline constexpr std::array<std::pair<LocalizationStatus, const char*>, 8> EnumNames(
    LocalizationStatus) {
  return {{{LocalizationStatus::kOk, "ok"},
           {LocalizationStatus::kNoMap, "no_map"},
           {LocalizationStatus::kBadPrior, "bad_prior"},
           {LocalizationStatus::kDiverged, "diverged"},
           {LocalizationStatus::kSolveFailed, "solve_failed"},
           {LocalizationStatus::kLowInliers, "low_inliers"},
           {LocalizationStatus::kFarFromPrior, "far_from_prior"},
           {LocalizationStatus::kForwardSearchAtEnd, "forward_search_at_end"}}};
}

struct LocalizationResult {
  bool success = false;
  LocalizationStatus status = LocalizationStatus::kOk;
  std::string reason;  // why success is false, or "" on success
  Rigid3d cam_from_map;
  /// 6x6 covariance in the tangent of docs/conventions.md ([rotation rad, translation m], a left
  /// increment); for ceres/hybrid Ceres' at the last solve times covariance_scale (along the
  /// start's forward axis partly the start's, with solve_forward_share < 1), the prior's for mlp
  /// (and for a held last pass), with the ground's information added where the last pass was
  /// snapped to the road.
  Matrix6d covariance = Matrix6d::Zero();
  std::vector<PassResult> passes;
  StageTimes times;  // all passes
};

/// Thread-compatible (one Localize at a time per instance).
class Localizer {
 public:
  /// `map`: what the localizer projects (an LHMap or a full voxel map), in the map frame.
  /// `cam_from_velo`: the rig's extrinsics (the crop box is defined in the LiDAR frame).
  /// `networks` loads one network per distinct checkpoint of options.models (a bad one throws
  /// lhmap::FileError naming it); options the networks cannot serve throw std::invalid_argument.
  Localizer(const LocalizerOptions& options, const PoseNetworkSource& networks, PointMap map,
            const Rigid3d& cam_from_velo);
  ~Localizer();
  Localizer(const Localizer&) = delete;
  Localizer& operator=(const Localizer&) = delete;

  /// `image_bgr`: CV_8UC3 of `camera`'s size (throws std::invalid_argument otherwise).
  /// `cam_from_map_prior`: the rough pose to start from.
  LocalizationResult Localize(const cv::Mat& image_bgr, const PinholeCamera& camera,
                              const Rigid3d& cam_from_map_prior);

  /// The points the edge alignment pulls onto the image's edges, in place of the projected map's:
  /// an edge layer (`make-lhmap --select edges`, docs/maps.md) kept beside an LHMap whose points
  /// were chosen for the network. Without one the edge alignment uses the map.
  void SetEdgeMap(PointMap edge_map);

  const LocalizerOptions& options() const { return options_; }
  size_t map_size() const { return map_.size(); }
  /// The networks loaded: one per distinct checkpoint in options.models.
  size_t network_count() const { return networks_.size(); }

 private:
  struct Frame;        // one Localize call's image, cameras and buffers
  struct PassOutcome;  // one pass from one start
  struct LastSolve;    // what the passes leave for the edge alignment and the result

  static void CheckImage(const cv::Mat& image_bgr, const PinholeCamera& camera);
  void PrepareFrame(const cv::Mat& image_bgr, const PinholeCamera& camera, Frame* frame);
  /// The local map cropped and projected at `cam_from_map` into the frame's buffers (valid until
  /// the next projection), and the network's depth input made from it.
  const DepthImage& ProjectAt(const Rigid3d& cam_from_map, Frame* frame,
                              cv::Mat* depth_input) const;
  PoseQuery QueryOfPass(int pass) const;
  /// One pass from `from`; `ran` (may be null): the network's output at `from` for this pass's
  /// query, already run (the forward search's pick), so that the network is not run again.
  PassOutcome RunPass(int pass, const Rigid3d& from, Frame* frame,
                      const PoseNetworkOutput* ran = nullptr);
  /// The pass's start moved along the camera's forward axis (forward_search); `picked` receives
  /// the network's output at that start when the scan ran the pass's own query there.
  Rigid3d SearchForward(int pass, const Rigid3d& from, Frame* frame, double* shift_m,
                        StageTimes* times, std::optional<PoseNetworkOutput>* picked);
  void SolvePass(int pass, const Rigid3d& from, const DepthImage& depth,
                 const PoseNetworkOutput& out, Frame* frame, PassOutcome* outcome) const;
  PassOutcome ChooseBetweenStarts(int pass, PassOutcome from_solve, const Rigid3d& mlp_start,
                                  Frame* frame, Rigid3d* estimate);
  bool AcceptPass(int pass, const PassOutcome& outcome, const Rigid3d& estimate, LastSolve* last,
                  LocalizationResult* result) const;
  bool WantsSecondStart(int pass, const PassResult& pass_result) const;
  void AlignToEdges(const cv::Mat& image_bgr, const PinholeCamera& camera, const LastSolve& last,
                    Frame* frame, Rigid3d* estimate, LocalizationResult* result) const;
  /// ground: the estimate snapped to the road plane below it, recorded in `pass`.
  void SnapToRoad(Frame* frame, Rigid3d* estimate, PassResult* pass,
                  LocalizationResult* result) const;
  void Finish(const Rigid3d& estimate, const Rigid3d& prior, const LastSolve& last,
              LocalizationResult* result) const;

  LocalizerOptions options_;
  std::vector<std::unique_ptr<PoseNetwork>> networks_;  // one per distinct checkpoint
  std::vector<size_t> network_of_pass_;                 // per pass: its index in networks_
  PointMap map_;
  std::unique_ptr<MapIndex> index_;
  PointMap edge_map_;                     // SetEdgeMap: empty without one
  std::unique_ptr<MapIndex> edge_index_;  // over edge_map_
  Rigid3d cam_from_velo_;
  CropOptions ground_crop_;  // GroundCrop of options_.ground
};

}  // namespace lhmap::pipeline
