// Map building (lhmap::mapping, the only target that includes PCL).
#include "lhmap/mapping/map_build.h"

#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_types.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <unordered_map>

#include "lhmap/core/config.h"
#include "lhmap/core/progress.h"
#include "lhmap/mapping/deskew.h"

namespace lhmap {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZI>;

Cloud::Ptr VoxelDown(const Cloud::Ptr& in, double leaf) {
  Cloud::Ptr out(new Cloud);
  if (in->empty()) return out;
  pcl::VoxelGrid<pcl::PointXYZI> grid;
  grid.setLeafSize(static_cast<float>(leaf), static_cast<float>(leaf), static_cast<float>(leaf));
  grid.setInputCloud(in);
  grid.filter(*out);
  return out;
}

// The global map as 64 m tiles, each voxelized on its own (PCL's VoxelGrid indexes voxels with
// 32-bit integers, too few for a whole city at 0.1 m) and again whenever it has doubled.
class TiledMap {
 public:
  explicit TiledMap(double voxel_m) : voxel_m_(voxel_m) {}

  void Add(const pcl::PointXYZI& p) {
    const int64_t key = (static_cast<int64_t>(std::floor(p.x / kTileM)) & 0xFFFFF) |
                        ((static_cast<int64_t>(std::floor(p.y / kTileM)) & 0xFFFFF) << 20) |
                        ((static_cast<int64_t>(std::floor(p.z / kTileM)) & 0xFFFFF) << 40);
    Tile& tile = tiles_[key];
    if (!tile.cloud) tile.cloud.reset(new Cloud);
    tile.cloud->push_back(p);
    if (tile.cloud->size() > 2 * tile.voxelized + 200000) {
      tile.cloud = VoxelDown(tile.cloud, voxel_m_);
      tile.voxelized = tile.cloud->size();
    }
  }

  size_t size() const {
    size_t n = 0;
    for (const auto& [key, tile] : tiles_) n += tile.cloud->size();
    return n;
  }

  Cloud::Ptr Finish() {
    Cloud::Ptr all(new Cloud);
    // Deterministic order: by tile key.
    std::vector<int64_t> keys;
    for (const auto& [key, tile] : tiles_) keys.push_back(key);
    std::sort(keys.begin(), keys.end());
    for (int64_t key : keys) *all += *VoxelDown(tiles_[key].cloud, voxel_m_);
    return all;
  }

 private:
  static constexpr double kTileM = 64.0;
  struct Tile {
    Cloud::Ptr cloud;
    size_t voxelized = 0;
  };
  double voxel_m_;
  std::unordered_map<int64_t, Tile> tiles_;
};

}  // namespace

void MapBuildOptions::Check() const {
  CheckInRange("ego_box_half_x_m", ego_box_half_x_m, 0.0, 50.0);
  CheckInRange("ego_box_half_y_m", ego_box_half_y_m, 0.0, 50.0);
  CheckInRange("scan_voxel_m", scan_voxel_m, 0.01, 10.0);
  CheckInRange("map_voxel_m", map_voxel_m, 0.01, 10.0);
  CheckInRange("outlier_neighbours", outlier_neighbours, 0, 1000);
  CheckInRange("outlier_stddev", outlier_stddev, 0.0, 100.0);
  CheckInRange("first_frame", first_frame, 0, 1e9);
  CheckInRange("last_frame", last_frame, -1, 1e9);
  CheckInRange("frame_step", frame_step, 1, 1e6);
}

PointMap BuildMap(const KittiSequence& seq, const MapBuildOptions& o, bool progress,
                  MapBuildStats* stats) {
  o.Check();
  if (!seq.has_poses()) {
    throw std::invalid_argument("sequence " + seq.sequence() + " has no poses: cannot build a map");
  }
  const auto t0 = std::chrono::steady_clock::now();
  MapBuildStats s;
  const int last = o.last_frame < 0 ? static_cast<int>(seq.size()) - 1
                                    : std::min(o.last_frame, static_cast<int>(seq.size()) - 1);
  TiledMap tiles(o.map_voxel_m);
  const size_t total = last >= o.first_frame ? (last - o.first_frame) / o.frame_step + 1 : 0;
  std::optional<SequenceMotion> motion;
  if (o.deskew) {
    std::vector<Rigid3d> map_from_velo;
    for (size_t f = 0; f < seq.size(); ++f) map_from_velo.push_back(seq.MapFromVelo(f));
    motion.emplace(std::move(map_from_velo), seq.times());
  }
  ProgressBar bar("build-map " + seq.sequence(), total, progress);
  for (int f = o.first_frame; f <= last; f += o.frame_step) {
    const LidarScan scan = seq.ReadScan(f);
    std::optional<SweepDeskew> deskew;
    if (motion) deskew.emplace(motion->At(f));
    Cloud::Ptr cloud(new Cloud);
    cloud->reserve(scan.size());
    for (size_t i = 0; i < scan.size(); ++i) {
      const Eigen::Vector3f& raw = scan.points[i];
      // The ego box is the car's body, which moves with the sensor: cut before de-skewing.
      if (std::abs(raw.x()) < o.ego_box_half_x_m && std::abs(raw.y()) < o.ego_box_half_y_m) {
        continue;
      }
      const Eigen::Vector3f p = deskew ? (*deskew)(raw) : raw;
      pcl::PointXYZI q;
      q.x = p.x();
      q.y = p.y();
      q.z = p.z();
      q.intensity = scan.reflectance[i];
      cloud->push_back(q);
    }
    s.raw_points += scan.size();
    // Voxelize in the LiDAR frame (bounded extent), then move into the map frame.
    const Cloud::Ptr down = VoxelDown(cloud, o.scan_voxel_m);
    s.after_scan_voxel += down->size();
    const Eigen::Matrix4f m = seq.MapFromVelo(f).ToMatrix4x4().cast<float>();
    for (const auto& p : *down) {
      const Eigen::Vector4f q = m * Eigen::Vector4f(p.x, p.y, p.z, 1.0f);
      pcl::PointXYZI r;
      r.x = q.x();
      r.y = q.y();
      r.z = q.z();
      r.intensity = p.intensity;
      tiles.Add(r);
    }
    ++s.scans;
    bar.Update(s.scans);
  }
  Cloud::Ptr map = tiles.Finish();
  s.after_map_voxel = map->size();
  if (o.outlier_neighbours > 0 && map->size() > static_cast<size_t>(o.outlier_neighbours)) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZI> sor;
    sor.setInputCloud(map);
    sor.setMeanK(o.outlier_neighbours);
    sor.setStddevMulThresh(o.outlier_stddev);
    Cloud::Ptr kept(new Cloud);
    sor.filter(*kept);
    map = kept;
  }
  PointMap out;
  out.points.reserve(map->size());
  for (const auto& p : *map) {
    out.points.emplace_back(p.x, p.y, p.z);
    out.intensity.push_back(p.intensity);
  }
  s.final_points = out.size();
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  bar.Finish();
  if (stats) *stats = s;
  return out;
}

}  // namespace lhmap
