// LiDAR pose refinement of a KITTI-format sequence (`lhmap refine-poses`, docs/maps.md, "Refining
// poses"): each scan registered (PCL's GICP or NDT) to a local map of its neighbours, seeded by
// the given poses' relative motion, so that a drifting GPS/IMU trajectory becomes a self-consistent
// LiDAR one (CMRNet built its KITTI maps from LiDAR-SLAM poses for the same reason). And the
// measure of how well scans placed by a trajectory agree: their point-to-plane overlap.
#pragma once

#include <array>
#include <string>
#include <utility>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/core/kitti.h"

namespace lhmap {

/// How registration works on one method's terms (config key `refine_poses.method`, by name).
enum class RegistrationMethod { kGicp, kNdt };
inline constexpr std::array<std::pair<RegistrationMethod, const char*>, 2> EnumNames(
    RegistrationMethod) {
  return {{{RegistrationMethod::kGicp, "gicp"}, {RegistrationMethod::kNdt, "ndt"}}};
}

/// YAML section `refine_poses`.
struct PoseRefinementOptions {
  RegistrationMethod method = RegistrationMethod::kGicp;
  int neighbours = 8;  // the local map: this many scans before (first pass) or on each side
  int passes = 2;      // 1: the forward sweep; each further pass registers every scan again to
                       // both sides' refined scans
  double scan_voxel_m = 0.3;  // the scan registered, voxel-filtered
  double map_voxel_m = 0.2;   // the local map, voxel-filtered
  double min_range_m = 3.0;   // points nearer (the car itself) or
  double max_range_m = 60.0;  // further than this from the LiDAR are dropped
  double max_correspondence_m = 1.0;
  int max_iterations = 40;
  double ndt_resolution_m = 1.0;    // ndt: the voxel of its normal distributions
  double max_correction_m = 2.0;    // a registration that moves its seed further is rejected
  double max_correction_deg = 5.0;  // (the seed is kept and counted)
  bool deskew = false;  // de-skew each sweep with the given poses' motion (KITTI raw drives;
                        // lhmap/mapping/deskew.h)

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("method", method);
    v("neighbours", neighbours);
    v("passes", passes);
    v("scan_voxel_m", scan_voxel_m);
    v("map_voxel_m", map_voxel_m);
    v("min_range_m", min_range_m);
    v("max_range_m", max_range_m);
    v("max_correspondence_m", max_correspondence_m);
    v("max_iterations", max_iterations);
    v("ndt_resolution_m", ndt_resolution_m);
    v("max_correction_m", max_correction_m);
    v("max_correction_deg", max_correction_deg);
    v("deskew", deskew);
  }
  void Check() const;
};

/// How the overlap of two scans is measured.
struct OverlapOptions {
  int frame_gap = 10;            // scans i and i + frame_gap
  double voxel_m = 0.2;          // both scans voxel-filtered first
  double max_range_m = 40.0;     // points further from their LiDAR are left out
  int plane_neighbours = 10;     // a point's plane: its nearest neighbours in the other scan
  double max_neighbour_m = 0.5;  // all within this distance, else the point is left out
  double max_flatness = 0.1;  // and flat: smallest / middle eigenvalue of their scatter below this
  bool deskew = false;        // each scan de-skewed with the measured poses' own motion first

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("frame_gap", frame_gap);
    v("voxel_m", voxel_m);
    v("max_range_m", max_range_m);
    v("plane_neighbours", plane_neighbours);
    v("max_neighbour_m", max_neighbour_m);
    v("max_flatness", max_flatness);
    v("deskew", deskew);
  }
  void Check() const;
};

/// The median, over every pair of scans frame_gap apart and every point of the later scan that
/// has a plane in the earlier one, of the point's distance to that plane (m), with the scans placed
/// by `map_from_cam0` (one pose per frame). -1 when no pair has such a point.
double MedianPointToPlaneOverlap(const KittiSequence& sequence,
                                 const std::vector<Rigid3d>& map_from_cam0,
                                 const OverlapOptions& options);

struct PoseRefinementResult {
  std::vector<Rigid3d> map_from_cam0;  // frame 0 keeps its given pose: it anchors the map frame
  int registrations = 0;
  int rejected = 0;  // failed to converge or moved the seed beyond the max_correction limits
  double seconds = 0.0;
};

/// Refines `map_from_cam0` (one pose per frame of `sequence`). Pass 1 goes forward: scan i starts
/// at refined pose i-1 times the given motion from i-1 to i, and is registered to the local map of
/// the `neighbours` refined scans before it. Each further pass registers every scan but the first
/// to its neighbours on both sides at their refined poses. Throws std::invalid_argument for a pose
/// count that differs from the sequence's or invalid options.
PoseRefinementResult RefinePoses(const KittiSequence& sequence,
                                 const std::vector<Rigid3d>& map_from_cam0,
                                 const PoseRefinementOptions& options, bool progress);

}  // namespace lhmap
