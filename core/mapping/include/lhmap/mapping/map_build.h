// The global LiDAR map of a KITTI-format sequence (docs/maps.md): every scan into the map frame,
// voxelized and cleaned with PCL. lhmap::mapping is the only target that links PCL.
#pragma once

#include "lhmap/core/kitti.h"
#include "lhmap/core/point_map.h"

namespace lhmap {

struct MapBuildOptions {
  double ego_box_half_x_m = 3.0;  // points with |x| and |y| below these (LiDAR frame) are the car
  double ego_box_half_y_m = 3.0;
  double scan_voxel_m = 0.1;    // per-scan voxel grid (PCL VoxelGrid)
  double map_voxel_m = 0.1;     // global voxel grid, per 64 m tile (PCL VoxelGrid)
  int outlier_neighbours = 40;  // statistical outlier removal (0: off)
  double outlier_stddev = 0.3;
  int first_frame = 0;
  int last_frame = -1;  // -1: to the end
  int frame_step = 1;
  bool deskew = false;  // de-skew each sweep with the poses' motion (KITTI raw drives;
                        // lhmap/mapping/deskew.h)

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("ego_box_half_x_m", ego_box_half_x_m);
    v("ego_box_half_y_m", ego_box_half_y_m);
    v("scan_voxel_m", scan_voxel_m);
    v("map_voxel_m", map_voxel_m);
    v("outlier_neighbours", outlier_neighbours);
    v("outlier_stddev", outlier_stddev);
    v("first_frame", first_frame);
    v("last_frame", last_frame);
    v("frame_step", frame_step);
    v("deskew", deskew);
  }
  void Check() const;
};

struct MapBuildStats {
  size_t scans = 0, raw_points = 0, after_scan_voxel = 0, after_map_voxel = 0, final_points = 0;
  double seconds = 0.0;
};

/// Every scan into the map frame with its pose and Tr (de-skewed first with `deskew`), ego box
/// removed, voxelized per scan and over the whole map, then statistical outlier removal. Scans are
/// streamed and the map is re-voxelized per tile as it grows, so memory stays bounded by the map,
/// not the raw scans.
PointMap BuildMap(const KittiSequence& sequence, const MapBuildOptions& options, bool progress,
                  MapBuildStats* stats = nullptr);

}  // namespace lhmap
