// The pose-regression network as the localizer sees it (docs/localizer.md, "The network
// interface"): plain data in (the frame's prepared image, the map's depth image projected at the
// current estimate), plain data out (the MLP's pose correction, per-pixel flow and heat). No
// LibTorch types: lhmap::nn implements it with LibTorch, tests with scripted fakes, and the
// localizer (lhmap::pipeline) builds, runs and is tested without the learning framework.
#pragma once

#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "lhmap/core/geometry.h"

namespace lhmap {

/// What a network takes and can be asked for.
struct PoseNetworkInfo {
  int input_width = 0;  // pixels of both inputs
  int input_height = 0;
  bool has_coarse_level = false;  // PoseQuery::from_coarse is allowed
};

/// One call's requests beyond the pose.
struct PoseQuery {
  bool flow = true;            // false: the pose alone (flow and heat stay empty)
  int match_displacement = 0;  // > 0: the matching reach for this call (0: the network's own)
  bool from_coarse = false;    // match around the coarse level's flow (needs has_coarse_level)
  bool fine_level = true;      // false: the flow without the network's finest matching level
};

/// One call's outputs, in the pixels of the network's input.
struct PoseNetworkOutput {
  /// The MLP's correction: gt_cam_from_map ~= correction * (the pose the depth was projected at).
  Rigid3d correction;
  /// With PoseQuery::flow: CV_32F planes of the input's size, where the map point at each pixel
  /// should move (x right, y down), and the heat (per-pixel residual weights, sum 1).
  cv::Mat flow_x_px, flow_y_px, heat;
};

/// One loaded network. A localizer sets a frame's image once and runs the network once per pass
/// (or twice where a pass runs from two starts): an implementation may encode the image once.
class PoseNetwork {
 public:
  virtual ~PoseNetwork() = default;
  virtual PoseNetworkInfo info() const = 0;
  /// The frame's image: CV_32FC3, RGB, ImageNet-normalised, of the input size (BgrToNetworkInput).
  virtual void SetImage(const cv::Mat& image_input) = 0;
  /// `depth_input`: CV_32F of the input size, metres / 100 (0 = no point). Needs SetImage first.
  virtual PoseNetworkOutput Run(const cv::Mat& depth_input, const PoseQuery& query) = 0;
};

/// Where a localizer gets its networks: what they take (known before any file is read) and how to
/// load one from a checkpoint file (throws lhmap::FileError naming a bad file).
struct PoseNetworkSource {
  PoseNetworkInfo info;
  std::function<std::unique_ptr<PoseNetwork>(const std::string& checkpoint)> load;
};

}  // namespace lhmap
