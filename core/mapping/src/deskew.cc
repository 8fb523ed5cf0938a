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

}  // namespace

SweepDeskew::SweepDeskew(const SweepMotion& motion)
    : sweep_period_s_(motion.sweep_period_s), rotation_(kBins), translation_(kBins) {
  if (!(motion.sweep_period_s > 0.0) || !(motion.earlier_dt_s > 0.0) ||
      !(motion.later_dt_s > 0.0)) {
    throw std::invalid_argument("de-skewing: the sweep period and frame intervals must be > 0");
  }
  for (int b = 0; b < kBins; ++b) {
    const double azimuth = -kPi + (b + 0.5) * (2.0 * kPi / kBins);
    const double s = OffsetOfAzimuth(azimuth, sweep_period_s_);
    const Rigid3d velo_from_point_time = motion.VeloFromVeloAt(s);  // s is never 0 at a bin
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

LidarScan ReadDeskewedScan(const KittiSequence& sequence, const SequenceMotion& motion,
                           size_t index) {
  const SweepDeskew deskew(motion.At(index));
  return DeskewScan(sequence.ReadScan(index), deskew);
}

}  // namespace lhmap
