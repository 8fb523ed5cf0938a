#include "lhmap/core/sequence_motion.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace lhmap {
namespace {

double MedianInterval(const std::vector<double>& times_s) {
  std::vector<double> dt;
  dt.reserve(times_s.size());
  for (size_t i = 1; i < times_s.size(); ++i) dt.push_back(times_s[i] - times_s[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return dt[dt.size() / 2];
}

}  // namespace

SequenceMotion::SequenceMotion(std::vector<Rigid3d> map_from_velo, std::vector<double> times_s)
    : map_from_velo_(std::move(map_from_velo)), times_s_(std::move(times_s)) {
  const size_t n = map_from_velo_.size();
  if (n < 2) {
    throw std::invalid_argument(
        "de-skewing needs the poses of at least two frames (map.deskew, refine_poses.deskew, "
        "overlap.deskew)");
  }
  if (times_s_.size() != n) {
    throw std::invalid_argument("de-skewing: " + std::to_string(n) + " poses but " +
                                std::to_string(times_s_.size()) + " frame times");
  }
  for (size_t i = 1; i < n; ++i) {
    if (!(times_s_[i] > times_s_[i - 1])) {
      throw std::invalid_argument(
          "de-skewing: the frame times (times.txt) do not increase at frame " + std::to_string(i));
    }
  }
  sweep_period_s_ = MedianInterval(times_s_);
}

SweepMotion SequenceMotion::At(size_t index) const {
  const size_t n = size();
  if (index >= n) {
    throw std::invalid_argument("de-skewing: frame " + std::to_string(index) + " of " +
                                std::to_string(n));
  }
  const Rigid3d velo_from_map = map_from_velo_[index].Inverse();
  SweepMotion m;
  m.sweep_period_s = sweep_period_s_;
  if (index > 0) {
    m.velo_from_earlier_velo = velo_from_map * map_from_velo_[index - 1];
    m.earlier_dt_s = times_s_[index] - times_s_[index - 1];
  }
  if (index + 1 < n) {
    m.velo_from_later_velo = velo_from_map * map_from_velo_[index + 1];
    m.later_dt_s = times_s_[index + 1] - times_s_[index];
  }
  // At an end, the other side's motion continued: the step back to the earlier frame, reversed,
  // is the step forward (and the other way round).
  if (index == 0) {
    m.velo_from_earlier_velo = m.velo_from_later_velo.Inverse();
    m.earlier_dt_s = m.later_dt_s;
  } else if (index + 1 == n) {
    m.velo_from_later_velo = m.velo_from_earlier_velo.Inverse();
    m.later_dt_s = m.earlier_dt_s;
  }
  return m;
}

Rigid3d SweepMotion::VeloFromVeloAt(double offset_s) const {
  if (offset_s == 0.0) return Rigid3d();
  return offset_s > 0.0 ? Interpolate(Rigid3d(), velo_from_later_velo, offset_s / later_dt_s)
                        : Interpolate(Rigid3d(), velo_from_earlier_velo, -offset_s / earlier_dt_s);
}

Rigid3d SequenceMotion::MapFromVeloAt(size_t index, double offset_s) const {
  const SweepMotion m = At(index);  // checks the index
  const Rigid3d& here = map_from_velo_[index];
  if (offset_s == 0.0) return here;
  return here * m.VeloFromVeloAt(offset_s);
}

}  // namespace lhmap
