// De-skewing a LiDAR sweep (docs/maps.md, "De-skewing scans").
#include "lhmap/mapping/deskew.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace lhmap {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Clockwise seen from above, facing forward at the frame's time (deskew.h).
double OffsetOfAzimuth(double azimuth_rad, double sweep_period_s) {
  return -azimuth_rad / (2.0 * kPi) * sweep_period_s;
}

double MedianInterval(const std::vector<double>& times_s) {
  std::vector<double> dt;
  dt.reserve(times_s.size());
  for (size_t i = 1; i < times_s.size(); ++i) dt.push_back(times_s[i] - times_s[i - 1]);
  std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
  return dt[dt.size() / 2];
}

}  // namespace

SweepMotion SweepMotionAt(const std::vector<Rigid3d>& map_from_velo,
                          const std::vector<double>& times_s, size_t index) {
  const size_t n = map_from_velo.size();
  if (n < 2) {
    throw std::invalid_argument(
        "de-skewing needs the poses of at least two frames (map.deskew, refine_poses.deskew, "
        "overlap.deskew)");
  }
  if (times_s.size() != n) {
    throw std::invalid_argument("de-skewing: " + std::to_string(n) + " poses but " +
                                std::to_string(times_s.size()) + " frame times");
  }
  if (index >= n) {
    throw std::invalid_argument("de-skewing: frame " + std::to_string(index) + " of " +
                                std::to_string(n));
  }
  for (size_t i = 1; i < n; ++i) {
    if (!(times_s[i] > times_s[i - 1])) {
      throw std::invalid_argument(
          "de-skewing: the frame times (times.txt) do not increase at frame " + std::to_string(i));
    }
  }
  const Rigid3d velo_from_map = map_from_velo[index].Inverse();
  SweepMotion m;
  m.sweep_period_s = MedianInterval(times_s);
  if (index > 0) {
    m.velo_from_earlier_velo = velo_from_map * map_from_velo[index - 1];
    m.earlier_dt_s = times_s[index] - times_s[index - 1];
  }
  if (index + 1 < n) {
    m.velo_from_later_velo = velo_from_map * map_from_velo[index + 1];
    m.later_dt_s = times_s[index + 1] - times_s[index];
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

SweepDeskew::SweepDeskew(const SweepMotion& motion)
    : sweep_period_s_(motion.sweep_period_s), rotation_(kBins), translation_(kBins) {
  if (!(motion.sweep_period_s > 0.0) || !(motion.earlier_dt_s > 0.0) ||
      !(motion.later_dt_s > 0.0)) {
    throw std::invalid_argument("de-skewing: the sweep period and frame intervals must be > 0");
  }
  for (int b = 0; b < kBins; ++b) {
    const double azimuth = -kPi + (b + 0.5) * (2.0 * kPi / kBins);
    const double s = OffsetOfAzimuth(azimuth, sweep_period_s_);
    const Rigid3d velo_from_point_time =
        s >= 0.0 ? Interpolate(Rigid3d(), motion.velo_from_later_velo, s / motion.later_dt_s)
                 : Interpolate(Rigid3d(), motion.velo_from_earlier_velo, -s / motion.earlier_dt_s);
    rotation_[b] = velo_from_point_time.rotation.toRotationMatrix().cast<float>();
    translation_[b] = velo_from_point_time.translation.cast<float>();
  }
}

int SweepDeskew::Bin(const Eigen::Vector3f& point) const {
  const double azimuth = std::atan2(static_cast<double>(point.y()), static_cast<double>(point.x()));
  const int b = static_cast<int>(std::floor((azimuth + kPi) / (2.0 * kPi) * kBins));
  return std::clamp(b, 0, kBins - 1);
}

double SweepDeskew::TimeOffset(const Eigen::Vector3f& point) const {
  const double azimuth = std::atan2(static_cast<double>(point.y()), static_cast<double>(point.x()));
  return OffsetOfAzimuth(azimuth, sweep_period_s_);
}

Eigen::Vector3f SweepDeskew::operator()(const Eigen::Vector3f& point) const {
  const int b = Bin(point);
  return rotation_[b] * point + translation_[b];
}

LidarScan DeskewScan(const LidarScan& scan, const SweepDeskew& deskew) {
  LidarScan out;
  out.reflectance = scan.reflectance;
  out.points.reserve(scan.size());
  for (const Eigen::Vector3f& p : scan.points) out.points.push_back(deskew(p));
  return out;
}

LidarScan ReadDeskewedScan(const KittiSequence& sequence, const std::vector<Rigid3d>& map_from_velo,
                           size_t index) {
  const SweepDeskew deskew(SweepMotionAt(map_from_velo, sequence.times(), index));
  return DeskewScan(sequence.ReadScan(index), deskew);
}

}  // namespace lhmap
