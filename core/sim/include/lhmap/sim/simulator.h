// KITTI-format driving sequences from a procedural city, ray-cast with Embree (docs/simulator.md).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/sim/sim_options.h"

namespace lhmap {

/// One simulated sequence: its world, trajectory, calibration, and frames rendered on demand.
class SequenceSimulator {
 public:
  /// The sequence `index` of `options` (its name, seed and frame count). Throws
  /// std::invalid_argument for invalid options.
  SequenceSimulator(const SimOptions& options, size_t index);
  ~SequenceSimulator();
  SequenceSimulator(const SequenceSimulator&) = delete;
  SequenceSimulator& operator=(const SequenceSimulator&) = delete;

  const std::string& name() const;
  size_t num_frames() const;
  const KittiCalibration& calibration() const;
  PinholeCamera camera2() const;
  /// Ground truth in KITTI's convention: camera 0 at frame 0 is the map frame.
  const std::vector<Rigid3d>& map_from_cam0() const;
  double time_s(size_t frame) const;

  /// Camera 2's image of the frame (8-bit BGR).
  cv::Mat RenderImage(size_t frame) const;
  /// The Velodyne scan of the frame, in the Velodyne frame.
  LidarScan Scan(size_t frame) const;
  /// Distance (m) along the ray from camera 2's centre through `pixel` to the first surface at the
  /// frame's time, or a negative value if the ray hits nothing.
  double DepthAlongPixelRay(size_t frame, const Eigen::Vector2d& pixel) const;

  /// Writes the sequence into root/sequences/NAME/ and root/poses/NAME.txt.
  void Write(const std::string& root, bool progress) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Writes every sequence of `options` under `root` (the KITTI odometry layout).
void SimulateDataset(const SimOptions& options, const std::string& root, bool progress);

}  // namespace lhmap
