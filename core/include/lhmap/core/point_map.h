// LiDAR maps: global map building from a KITTI sequence, PCD files, a spatial index and the local
// map crop of docs/conventions.md (docs/maps.md).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/core/kitti.h"

namespace lhmap {

/// A point cloud in the map frame (KITTI: camera 0 of frame 0), metres, with LiDAR intensity.
struct PointMap {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> intensity;
  size_t size() const { return points.size(); }
};

/// Binary PCD with fields x y z intensity (float32), which PCL and CloudCompare open; written
/// atomically. Reading accepts ascii, binary and binary_compressed PCDs with x y z (intensity
/// optional); a malformed or truncated file is a FileError naming the file (and header line).
void WritePcd(const std::string& path, const PointMap& map);
PointMap ReadPcd(const std::string& path);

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
  }
  void Check() const;
};

struct MapBuildStats {
  size_t scans = 0, raw_points = 0, after_scan_voxel = 0, after_map_voxel = 0, final_points = 0;
  double seconds = 0.0;
};

/// Every scan into the map frame with its pose and Tr, ego box removed, voxelized per scan and
/// over the whole map, then statistical outlier removal. Scans are streamed and the map is
/// re-voxelized per tile as it grows, so memory stays bounded by the map, not the raw scans.
PointMap BuildMap(const KittiSequence& sequence, const MapBuildOptions& options, bool progress,
                  MapBuildStats* stats = nullptr);

struct CropOptions {
  double x_min_m = -10.0, x_max_m = 100.0;  // in the LiDAR frame at the pose
  double y_min_m = -25.0, y_max_m = 25.0;
  double z_min_m = -20.0, z_max_m = 40.0;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("x_min_m", x_min_m);
    v("x_max_m", x_max_m);
    v("y_min_m", y_min_m);
    v("y_max_m", y_max_m);
    v("z_min_m", z_min_m);
    v("z_max_m", z_max_m);
  }
  void Check() const;
};

/// A voxel-hash index over a map: points reordered by cell, so that a crop visits only the cells
/// its box overlaps.
class MapIndex {
 public:
  explicit MapIndex(const PointMap& map, double cell_m = 8.0);
  size_t size() const { return points_.size(); }

  /// The local map: points inside the crop box of `velo_from_map` (the LiDAR at the pose), moved
  /// into the camera frame with `cam_from_velo`. `map_indices` (may be null) receives each
  /// point's index in the PointMap the index was built from.
  void Crop(const Rigid3d& velo_from_map, const Rigid3d& cam_from_velo, const CropOptions& options,
            std::vector<Eigen::Vector3f>* points_in_cam, std::vector<uint32_t>* map_indices) const;

 private:
  static int64_t Key(int x, int y, int z);
  double cell_m_;
  std::vector<Eigen::Vector3f> points_;                               // cell order
  std::vector<uint32_t> original_;                                    // index into the source map
  std::unordered_map<int64_t, std::pair<uint32_t, uint32_t>> cells_;  // [begin, end)
  Eigen::Vector3i min_cell_, max_cell_;
};

}  // namespace lhmap
