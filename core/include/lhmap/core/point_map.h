// LiDAR maps: PCD files, a spatial index and the local map crop of docs/conventions.md
// (docs/maps.md). Building a map from a sequence is lhmap::mapping (lhmap/mapping/map_build.h).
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

/// The hash key of cube (x, y, z): 21 bits per axis (an index beyond +-2^20 wraps).
int64_t CubeKey(int x, int y, int z);
/// The indices floor(p / cell_m) of the cube of edge `cell_m` that holds `p`.
Eigen::Vector3i CubeOf(const Eigen::Vector3f& p, double cell_m);
/// The key of the cube of edge `cell_m` that holds `p` (CubeKey of CubeOf).
int64_t CubeKeyOf(const Eigen::Vector3f& p, double cell_m);

/// Per point, the largest difference of LiDAR intensity to another point of the map within
/// `radius_m` (0 for a point without neighbours or without intensity): a point well above the
/// edge alignment's intensity step lies on a reflectance edge (an edge layer, docs/maps.md).
/// Throws std::invalid_argument for a radius that is not positive and finite.
std::vector<float> IntensityContrast(const PointMap& map, double radius_m);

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
  double cell_m_;
  std::vector<Eigen::Vector3f> points_;                               // cell order
  std::vector<uint32_t> original_;                                    // index into the source map
  std::unordered_map<int64_t, std::pair<uint32_t, uint32_t>> cells_;  // [begin, end)
  Eigen::Vector3i min_cell_, max_cell_;
};

}  // namespace lhmap
