// Pose refinement by scan-to-local-map registration, and the point-to-plane overlap of scans
// (lhmap::mapping: PCL's GICP, NDT, voxel grid and k-d tree).
#include "lhmap/mapping/refine_poses.h"

#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/ndt.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/core/progress.h"
#include "lhmap/mapping/deskew.h"

namespace lhmap {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr VoxelDown(const Cloud::Ptr& in, double leaf) {
  Cloud::Ptr out(new Cloud);
  if (in->empty()) return out;
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
  grid.setInputCloud(in);
  grid.filter(*out);
  return out;
}

Eigen::Matrix4f ToMatrix(const Rigid3d& t) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<3, 3>(0, 0) = t.rotation.toRotationMatrix().cast<float>();
  m.block<3, 1>(0, 3) = t.translation.cast<float>();
  return m;
}

Rigid3d FromMatrix(const Eigen::Matrix4f& m) {
  const Eigen::Matrix3d r = m.block<3, 3>(0, 0).cast<double>();
  return Rigid3d(Eigen::Quaterniond(r).normalized(), m.block<3, 1>(0, 3).cast<double>());
}

Cloud::Ptr Transformed(const Cloud& in, const Rigid3d& to_from_in) {
  Cloud::Ptr out(new Cloud);
  out->reserve(in.size());
  const Eigen::Matrix3f r = to_from_in.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t = to_from_in.translation.cast<float>();
  for (const pcl::PointXYZ& p : in) {
    const Eigen::Vector3f q = r * p.getVector3fMap() + t;
    out->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
  }
  return out;
}

// Scans in their LiDAR frame, range-filtered (then de-skewed with `deskew_with`'s motion, the
// sequence's map_from_velo and times, when given) and voxelized, read once and kept while in use.
class ScanCache {
 public:
  ScanCache(const KittiSequence& sequence, double min_range_m, double max_range_m, double voxel_m,
            const SequenceMotion* deskew_with = nullptr)
      : sequence_(sequence),
        min_r_(min_range_m),
        max_r_(max_range_m),
        voxel_m_(voxel_m),
        deskew_with_(deskew_with) {}

  Cloud::ConstPtr Get(size_t frame) {
    auto it = scans_.find(frame);
    if (it != scans_.end()) return it->second;
    std::optional<SweepDeskew> deskew;
    if (deskew_with_ != nullptr) deskew.emplace(deskew_with_->At(frame));
    Cloud::Ptr raw(new Cloud);
    for (const Eigen::Vector3f& p : sequence_.ReadScan(frame).points) {
      const float r = p.norm();
      if (r < min_r_ || r > max_r_) continue;
      const Eigen::Vector3f q = deskew ? (*deskew)(p) : p;
      raw->push_back(pcl::PointXYZ(q.x(), q.y(), q.z()));
    }
    return scans_[frame] = VoxelDown(raw, voxel_m_);
  }
  /// Forgets the scans outside [first, last].
  void Keep(size_t first, size_t last) {
    for (auto it = scans_.begin(); it != scans_.end();) {
      it = it->first < first || it->first > last ? scans_.erase(it) : std::next(it);
    }
  }

 private:
  const KittiSequence& sequence_;
  double min_r_, max_r_, voxel_m_;
  const SequenceMotion* deskew_with_;
  std::map<size_t, Cloud::ConstPtr> scans_;
};

// The union of `frames`' scans in the map frame, voxelized.
Cloud::Ptr LocalMap(ScanCache* cache, const std::vector<Rigid3d>& map_from_velo,
                    const std::vector<size_t>& frames, double voxel_m) {
  Cloud::Ptr all(new Cloud);
  for (size_t f : frames) *all += *Transformed(*cache->Get(f), map_from_velo[f]);
  return VoxelDown(all, voxel_m);
}

// Registers `scan` (LiDAR frame) to `map` (map frame) from `seed` (map_from_velo). False when the
// method did not converge or its result lies beyond the correction limits from the seed.
bool Register(const PoseRefinementOptions& o, const Cloud::ConstPtr& scan, const Cloud::Ptr& map,
              const Rigid3d& seed, Rigid3d* map_from_velo) {
  Cloud aligned;
  Eigen::Matrix4f result;
  bool converged = false;
  if (o.method == RegistrationMethod::kGicp) {
    pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> gicp;
    gicp.setInputSource(scan);
    gicp.setInputTarget(map);
    gicp.setMaxCorrespondenceDistance(o.max_correspondence_m);
    gicp.setMaximumIterations(o.max_iterations);
    gicp.setTransformationEpsilon(1e-8);
    gicp.align(aligned, ToMatrix(seed));
    converged = gicp.hasConverged();
    result = gicp.getFinalTransformation();
  } else {
    pcl::NormalDistributionsTransform<pcl::PointXYZ, pcl::PointXYZ> ndt;
    ndt.setResolution(static_cast<float>(o.ndt_resolution_m));
    ndt.setInputSource(scan);
    ndt.setInputTarget(map);
    ndt.setMaximumIterations(o.max_iterations);
    ndt.setTransformationEpsilon(1e-6);
    ndt.setStepSize(0.1);
    ndt.align(aligned, ToMatrix(seed));
    converged = ndt.hasConverged();
    result = ndt.getFinalTransformation();
  }
  if (!converged || !result.allFinite()) return false;
  const Rigid3d refined = FromMatrix(result);
  const PoseError step = ComputePoseError(refined, seed);
  if (step.translation_m > o.max_correction_m || step.rotation_deg > o.max_correction_deg) {
    return false;
  }
  *map_from_velo = refined;
  return true;
}

// The distances to their planes of `later`'s points that have one in `earlier` (both map frame).
void PlaneDistances(const Cloud::Ptr& earlier, const Cloud& later, const OverlapOptions& o,
                    std::vector<double>* distances) {
  if (earlier->size() < static_cast<size_t>(o.plane_neighbours)) return;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(earlier);
  std::vector<int> ids(o.plane_neighbours);
  std::vector<float> d2(o.plane_neighbours);
  const float max_d2 = static_cast<float>(o.max_neighbour_m * o.max_neighbour_m);
  for (const pcl::PointXYZ& p : later) {
    if (tree.nearestKSearch(p, o.plane_neighbours, ids, d2) < o.plane_neighbours) continue;
    if (d2.back() > max_d2) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int id : ids) mean += (*earlier)[id].getVector3fMap().cast<double>();
    mean /= ids.size();
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int id : ids) {
      const Eigen::Vector3d q = (*earlier)[id].getVector3fMap().cast<double>() - mean;
      scatter += q * q.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(scatter);
    const Eigen::Vector3d lambda = eigen.eigenvalues();  // ascending
    if (!(lambda(0) <= o.max_flatness * lambda(1))) continue;
    const Eigen::Vector3d normal = eigen.eigenvectors().col(0);
    distances->push_back(std::abs(normal.dot(p.getVector3fMap().cast<double>() - mean)));
  }
}

std::vector<Rigid3d> MapFromVelo(const KittiSequence& sequence,
                                 const std::vector<Rigid3d>& map_from_cam0) {
  std::vector<Rigid3d> out;
  out.reserve(map_from_cam0.size());
  for (const Rigid3d& p : map_from_cam0) out.push_back(p * sequence.calibration().cam0_from_velo);
  return out;
}

void CheckPoseCount(const KittiSequence& sequence, const std::vector<Rigid3d>& poses) {
  if (poses.size() != sequence.size()) {
    throw std::invalid_argument("refine-poses: " + std::to_string(poses.size()) +
                                " poses for a sequence of " + std::to_string(sequence.size()) +
                                " frames");
  }
}

}  // namespace

void PoseRefinementOptions::Check() const {
  CheckInRange("refine_poses.neighbours", neighbours, 1, 100);
  CheckInRange("refine_poses.passes", passes, 1, 10);
  CheckInRange("refine_poses.scan_voxel_m", scan_voxel_m, 0.01, 10.0);
  CheckInRange("refine_poses.map_voxel_m", map_voxel_m, 0.01, 10.0);
  CheckInRange("refine_poses.min_range_m", min_range_m, 0.0, 1000.0);
  CheckInRange("refine_poses.max_range_m", max_range_m, min_range_m, 1000.0);
  CheckInRange("refine_poses.max_correspondence_m", max_correspondence_m, 0.01, 100.0);
  CheckInRange("refine_poses.max_iterations", max_iterations, 1, 1000);
  CheckInRange("refine_poses.ndt_resolution_m", ndt_resolution_m, 0.05, 20.0);
  CheckInRange("refine_poses.max_correction_m", max_correction_m, 0.0, 100.0);
  CheckInRange("refine_poses.max_correction_deg", max_correction_deg, 0.0, 180.0);
}

void OverlapOptions::Check() const {
  CheckInRange("overlap.frame_gap", frame_gap, 1, 100000);
  CheckInRange("overlap.voxel_m", voxel_m, 0.01, 10.0);
  CheckInRange("overlap.max_range_m", max_range_m, 1.0, 1000.0);
  CheckInRange("overlap.plane_neighbours", plane_neighbours, 3, 100);
  CheckInRange("overlap.max_neighbour_m", max_neighbour_m, 0.01, 10.0);
  CheckInRange("overlap.max_flatness", max_flatness, 0.0, 1.0);
}

double MedianPointToPlaneOverlap(const KittiSequence& sequence,
                                 const std::vector<Rigid3d>& map_from_cam0,
                                 const OverlapOptions& options) {
  options.Check();
  CheckPoseCount(sequence, map_from_cam0);
  const std::vector<Rigid3d> map_from_velo = MapFromVelo(sequence, map_from_cam0);
  std::optional<SequenceMotion> motion;
  if (options.deskew) motion.emplace(map_from_velo, sequence.times());
  ScanCache cache(sequence, 3.0, options.max_range_m, options.voxel_m, motion ? &*motion : nullptr);
  std::vector<double> distances;
  const size_t gap = static_cast<size_t>(options.frame_gap);
  for (size_t i = 0; i + gap < sequence.size(); ++i) {
    const Cloud::Ptr earlier = Transformed(*cache.Get(i), map_from_velo[i]);
    PlaneDistances(earlier, *Transformed(*cache.Get(i + gap), map_from_velo[i + gap]), options,
                   &distances);
    cache.Keep(i + 1, i + gap);
  }
  if (distances.empty()) return -1.0;
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  return distances[distances.size() / 2];
}

PoseRefinementResult RefinePoses(const KittiSequence& sequence,
                                 const std::vector<Rigid3d>& map_from_cam0,
                                 const PoseRefinementOptions& options, bool progress) {
  options.Check();
  CheckPoseCount(sequence, map_from_cam0);
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<Rigid3d> given = MapFromVelo(sequence, map_from_cam0);
  std::vector<Rigid3d> refined = given;
  PoseRefinementResult result;
  const size_t n = sequence.size(), k = static_cast<size_t>(options.neighbours);
  std::optional<SequenceMotion> motion;  // the given poses' motion de-skews every scan once
  if (options.deskew) motion.emplace(given, sequence.times());
  ScanCache scans(sequence, options.min_range_m, options.max_range_m, options.scan_voxel_m,
                  motion ? &*motion : nullptr);
  auto register_frame = [&](size_t i, const std::vector<size_t>& neighbours, const Rigid3d& seed) {
    const Cloud::ConstPtr source = scans.Get(i);  // the cached scan itself, not a copy
    const Cloud::Ptr map = LocalMap(&scans, refined, neighbours, options.map_voxel_m);
    ++result.registrations;
    refined[i] = seed;
    if (!Register(options, source, map, seed, &refined[i])) ++result.rejected;
  };
  // Pass 1, forward: the given motion from the refined previous pose, against the scans before.
  ProgressBar bar("refine-poses", static_cast<size_t>(options.passes) * (n - 1), progress);
  size_t done = 0;
  for (size_t i = 1; i < n; ++i) {
    std::vector<size_t> before;
    for (size_t j = i > k ? i - k : 0; j < i; ++j) before.push_back(j);
    register_frame(i, before, refined[i - 1] * (given[i - 1].Inverse() * given[i]));
    scans.Keep(i > k ? i - k : 0, i + 1);
    bar.Update(++done);
  }
  // Further passes: every scan but the anchor against both sides at their refined poses.
  for (int pass = 1; pass < options.passes; ++pass) {
    for (size_t i = 1; i < n; ++i) {
      std::vector<size_t> around;
      for (size_t j = i > k ? i - k : 0; j <= std::min(n - 1, i + k); ++j) {
        if (j != i) around.push_back(j);
      }
      register_frame(i, around, refined[i]);
      scans.Keep(i > k ? i - k : 0, std::min(n - 1, i + k + 1));
      bar.Update(++done);
    }
  }
  bar.Finish();
  const Rigid3d velo_from_cam0 = sequence.calibration().cam0_from_velo.Inverse();
  result.map_from_cam0.reserve(n);
  for (const Rigid3d& p : refined) result.map_from_cam0.push_back(p * velo_from_cam0);
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

}  // namespace lhmap
