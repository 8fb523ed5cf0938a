// De-skewing a spinning LiDAR's sweep (docs/maps.md, "De-skewing scans"). A Velodyne measures its
// points over one turn while the car moves, so a raw scan placed by one pose is smeared along the
// motion (~1 m a sweep at 10 m/s). KITTI's raw drives are stored that way; KITTI's odometry
// sequences were already compensated by the dataset's authors, and the simulator scans at one
// instant, so de-skewing is off by default (map.deskew, refine_poses.deskew, overlap.deskew).
//
// The sweep's timing: the scanner turns once a frame and the cameras are triggered when it faces
// forward (+x), the time the frame's pose belongs to (KITTI raw data devkit). It turns clockwise
// seen from above: the devkit's readme says counter-clockwise, but the raw drive's scans overlap
// worse de-skewed that way than not at all, and best clockwise (docs/maps.md, measured). A point at
// azimuth a = atan2(y, x) in (-pi, pi] was therefore measured -a / (2 pi) of a sweep after the
// frame's time: the left half before it, the right half after it.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/sequence_motion.h"

namespace lhmap {

/// Moves points measured during a sweep into the LiDAR frame at the frame's time: a point at
/// time offset s is moved by the sensor's pose at s, interpolated (slerp and linear, constant
/// velocity) from this frame's towards the neighbour on its side of the frame's time.
class SweepDeskew {
 public:
  explicit SweepDeskew(const SweepMotion& motion);
  Eigen::Vector3f operator()(const Eigen::Vector3f& point) const;
  /// The time offset of a point from the frame's time in seconds, in (-period / 2, period / 2].
  double TimeOffset(const Eigen::Vector3f& point) const;

 private:
  static constexpr int kBins = 4096;  // azimuth steps of the table: 0.09 deg, ~0.03 ms
  int Bin(const Eigen::Vector3f& point) const;
  double sweep_period_s_;
  std::vector<Eigen::Matrix3f> rotation_;  // kBins of each, by azimuth
  std::vector<Eigen::Vector3f> translation_;
};

/// Every point of `scan` de-skewed (reflectances unchanged).
LidarScan DeskewScan(const LidarScan& scan, const SweepDeskew& deskew);

/// The sequence's scan `index`, de-skewed with `motion` (the sequence's poses and times).
LidarScan ReadDeskewedScan(const KittiSequence& sequence, const SequenceMotion& motion,
                           size_t index);

}  // namespace lhmap
