// Training samples for PoseNet from KITTI-format sequences (docs/network.md, "Training data"):
// the image, the local map projected at a perturbed pose, the target correction and the
// ground-truth flow of every projected point. Plain data (OpenCV and Eigen), no LibTorch types.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/core/network_input.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"

namespace lhmap::nn {

struct SampleOptions {
  int input_height = 192;  // network input (the preset's)
  int input_width = 640;
  double resize_scale = 0.5;  // image and intrinsics resized first (1 for the paper preset)
  double max_t_m = 2.0;       // perturbation, uniform per axis (iteration 1 of the protocol)
  double max_r_deg = 10.0;
  // Weights shared across iterations (paper Table II): [t1, r1, t2, r2, ...]; each sample draws
  // one of these (max_t_m, max_r_deg) pairs. Empty: always max_t_m, max_r_deg.
  std::vector<double> noise_levels;
  double color_jitter = 0.1;      // brightness, contrast and saturation in [1 - j, 1 + j]
  double flip_probability = 0.5;  // horizontal flip with cx mirrored
  ProjectionOptions projection;
  CropOptions crop;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("input_height", input_height);
    v("input_width", input_width);
    v("resize_scale", resize_scale);
    v("max_t_m", max_t_m);
    v("max_r_deg", max_r_deg);
    v("noise_levels", noise_levels);
    v("color_jitter", color_jitter);
    v("flip_probability", flip_probability);
  }
  void Check() const;
};

struct TrainingSample {
  cv::Mat rgb;        // CV_32FC3, RGB order, ImageNet-normalised, input size (zero padding)
  cv::Mat depth;      // CV_32F, metres / 100, 0 = empty, input size
  cv::Mat flow;       // CV_32FC2, pixels: true pixel - projected pixel, at projected pixels
  cv::Mat flow_mask;  // CV_32F, 1 where `flow` holds a target
  /// The correction the network regresses: gt_cam_from_map = correction * init_cam_from_map.
  Rigid3d correction;
  Rigid3d init_cam_from_map, gt_cam_from_map;
  PinholeCamera camera;  // of the network input (resized, maybe mirrored)
};

/// A sample for the LHMap generation network: the same cropped map points projected at the
/// perturbed pose and at the ground truth (no augmentation).
struct MappingSample {
  TrainingSample base;   // rgb, depth (= init_depth), correction, poses, camera
  cv::Mat gt_depth;      // CV_32F, metres / 100, at the ground truth
  cv::Mat both_visible;  // CV_32F, 1 where the ground-truth pixel's point also wins the
                         // z-buffer in the perturbed view
  cv::Mat gt_to_init;    // CV_32FC2, for those pixels the perturbed-view pixel (x, y)
  cv::Mat gt_map_index;  // CV_32S, map point index at each ground-truth pixel (-1 empty)
};

/// One sequence with its map (built in memory at construction from the sequence's own scans unless
/// a PCD is given).
class SequenceSamples {
 public:
  /// `poses_path` (optional) replaces the sequence's poses (KittiSequence::UsePoses).
  SequenceSamples(const std::string& root, const std::string& sequence, const std::string& map_pcd,
                  const SampleOptions& options, const std::string& poses_path = "");
  size_t size() const { return sequence_->size(); }
  const KittiSequence& sequence() const { return *sequence_; }
  const PointMap& map() const { return *map_; }
  /// Builds the sample of `frame` with the random draws of `rng` (perturbation, augmentation).
  TrainingSample Build(size_t frame, std::mt19937_64& rng, bool augment) const;
  /// The LHMap network's sample of `frame`.
  MappingSample BuildMapping(size_t frame, std::mt19937_64& rng) const;

 private:
  SampleOptions options_;
  std::unique_ptr<KittiSequence> sequence_;
  std::unique_ptr<PointMap> map_;
  std::unique_ptr<MapIndex> index_;
};

/// Ground-truth flow for points seen from `init` (camera-frame points, their pixels) under the
/// correction: the pixel each point moves to minus its projected pixel; points that end up behind
/// the camera get no target. Fills `flow` and `mask` at the occupied pixels of `depth`.
void ComputeFlowTarget(const DepthImage& depth, const std::vector<Eigen::Vector3f>& points_in_init,
                       const Rigid3d& correction, cv::Mat* flow, cv::Mat* mask);

}  // namespace lhmap::nn
