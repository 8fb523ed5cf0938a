// A sensor's motion between a sequence's frames: where it was at the frames around one frame, and
// its pose at any time near that frame's (constant velocity towards the neighbour on that side).
// De-skewing a sweep (lhmap/mapping/deskew.h) and the simulator's swept scans
// (sim.lidar.sweep_motion) both use it.
#pragma once

#include <cstddef>
#include <vector>

#include "lhmap/core/geometry.h"

namespace lhmap {

/// The sensor's motion around one frame: where it was at the frames before and after, seen from
/// this frame's sensor frame, and how long before and after (seconds, > 0).
struct SweepMotion {
  Rigid3d velo_from_earlier_velo;
  Rigid3d velo_from_later_velo;
  double earlier_dt_s = 0.1;
  double later_dt_s = 0.1;
  double sweep_period_s = 0.1;  // one turn of the scanner

  /// The sensor's pose `offset_s` after the frame's time, in the frame's sensor frame: that share
  /// of the way (slerp and linear) to the neighbour on that side; the identity at offset 0.
  Rigid3d VeloFromVeloAt(double offset_s) const;
};

/// One sensor pose per frame (map_from_velo) and the frames' times, checked once.
class SequenceMotion {
 public:
  /// Throws std::invalid_argument for fewer than two frames, a pose count other than the times',
  /// or times that do not increase (naming the frame).
  SequenceMotion(std::vector<Rigid3d> map_from_velo, std::vector<double> times_s);

  size_t size() const { return map_from_velo_.size(); }
  /// The median interval between frames: one turn of a scanner that turns once a frame.
  double sweep_period_s() const { return sweep_period_s_; }

  /// The motion around frame `index`: its neighbours index - 1 and index + 1; at either end of the
  /// sequence the one neighbour's step continued. Throws std::invalid_argument past the end.
  SweepMotion At(size_t index) const;

  /// The sensor's pose `offset_s` after frame `index`'s time: this frame's pose moved that share
  /// of the way towards the neighbour on that side (slerp and linear; at an end, the other
  /// neighbour's step continued). The frame's own pose at offset 0.
  Rigid3d MapFromVeloAt(size_t index, double offset_s) const;

 private:
  std::vector<Rigid3d> map_from_velo_;
  std::vector<double> times_s_;
  double sweep_period_s_ = 0.0;
};

}  // namespace lhmap
