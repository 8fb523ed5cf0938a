#include "lhmap/core/point_map.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "lhmap/core/config.h"
#include "lhmap/core/parallel.h"

namespace lhmap {

void CropOptions::Check() const {
  CheckInRange("x_max_m", x_max_m, x_min_m, 1e4);
  CheckInRange("y_max_m", y_max_m, y_min_m, 1e4);
  CheckInRange("z_max_m", z_max_m, z_min_m, 1e4);
}

int64_t CubeKey(int x, int y, int z) {
  return (static_cast<int64_t>(x) & 0x1FFFFF) | ((static_cast<int64_t>(y) & 0x1FFFFF) << 21) |
         ((static_cast<int64_t>(z) & 0x1FFFFF) << 42);
}

Eigen::Vector3i CubeOf(const Eigen::Vector3f& p, double cell_m) {
  return (p.cast<double>() / cell_m).array().floor().cast<int>();
}

int64_t CubeKeyOf(const Eigen::Vector3f& p, double cell_m) {
  const Eigen::Vector3i c = CubeOf(p, cell_m);
  return CubeKey(c.x(), c.y(), c.z());
}

std::vector<float> IntensityContrast(const PointMap& map, double radius_m) {
  if (!(radius_m > 0.0) || !std::isfinite(radius_m)) {
    throw std::invalid_argument("IntensityContrast: the radius must be positive, got " +
                                std::to_string(radius_m));
  }
  std::vector<float> contrast(map.size(), 0.0f);
  if (map.intensity.size() != map.size()) return contrast;
  // Cubes of the radius's edge: a point's neighbours lie in its cube and the 26 around it.
  std::unordered_map<int64_t, std::vector<uint32_t>> cells;
  for (size_t i = 0; i < map.size(); ++i) {
    cells[CubeKeyOf(map.points[i], radius_m)].push_back(static_cast<uint32_t>(i));
  }
  const float r2 = static_cast<float>(radius_m * radius_m);
  ForEachBlock(static_cast<int64_t>(map.size()), 4096, [&](int64_t, int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) {
      const Eigen::Vector3f& p = map.points[i];
      const Eigen::Vector3i c = CubeOf(p, radius_m);
      float best = 0.0f;
      for (int dx = -1; dx <= 1; ++dx) {
        for (int dy = -1; dy <= 1; ++dy) {
          for (int dz = -1; dz <= 1; ++dz) {
            const auto it = cells.find(CubeKey(c.x() + dx, c.y() + dy, c.z() + dz));
            if (it == cells.end()) continue;
            for (uint32_t j : it->second) {
              if ((map.points[j] - p).squaredNorm() > r2) continue;
              best = std::max(best, std::abs(map.intensity[j] - map.intensity[i]));
            }
          }
        }
      }
      contrast[i] = best;
    }
  });
  return contrast;
}

MapIndex::MapIndex(const PointMap& map, double cell_m) : cell_m_(cell_m) {
  const size_t n = map.size();
  std::vector<int64_t> keys(n);
  min_cell_ = Eigen::Vector3i::Constant(std::numeric_limits<int>::max());
  max_cell_ = Eigen::Vector3i::Constant(std::numeric_limits<int>::min());
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3i c = CubeOf(map.points[i], cell_m);
    keys[i] = CubeKey(c.x(), c.y(), c.z());
    min_cell_ = min_cell_.cwiseMin(c);
    max_cell_ = max_cell_.cwiseMax(c);
  }
  std::vector<uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
  points_.reserve(n);
  original_ = order;
  for (size_t k = 0; k < n; ++k) {
    points_.push_back(map.points[order[k]]);
    if (k == 0 || keys[order[k]] != keys[order[k - 1]]) {
      cells_[keys[order[k]]] = {static_cast<uint32_t>(k), static_cast<uint32_t>(k)};
    }
    cells_[keys[order[k]]].second = static_cast<uint32_t>(k + 1);
  }
}

void MapIndex::Crop(const Rigid3d& velo_from_map, const Rigid3d& cam_from_velo,
                    const CropOptions& o, std::vector<Eigen::Vector3f>* points_in_cam,
                    std::vector<uint32_t>* map_indices) const {
  points_in_cam->clear();
  if (map_indices) map_indices->clear();
  if (points_.empty()) return;
  // Cells overlapped by the crop box: the map-frame bounding box of its corners.
  const Rigid3d map_from_velo = velo_from_map.Inverse();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(i & 1 ? o.x_max_m : o.x_min_m, i & 2 ? o.y_max_m : o.y_min_m,
                                 i & 4 ? o.z_max_m : o.z_min_m);
    const Eigen::Vector3d p = map_from_velo * corner;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3i c0 =
      (lo / cell_m_).array().floor().cast<int>().matrix().cwiseMax(min_cell_);
  const Eigen::Vector3i c1 =
      (hi / cell_m_).array().floor().cast<int>().matrix().cwiseMin(max_cell_);
  const Eigen::Matrix3f r_velo = velo_from_map.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t_velo = velo_from_map.translation.cast<float>();
  const Rigid3d cam_from_map = cam_from_velo * velo_from_map;
  const Eigen::Matrix3f r_cam = cam_from_map.rotation.toRotationMatrix().cast<float>();
  const Eigen::Vector3f t_cam = cam_from_map.translation.cast<float>();
  const float x0 = static_cast<float>(o.x_min_m), x1 = static_cast<float>(o.x_max_m);
  const float y0 = static_cast<float>(o.y_min_m), y1 = static_cast<float>(o.y_max_m);
  const float z0 = static_cast<float>(o.z_min_m), z1 = static_cast<float>(o.z_max_m);
  // The overlapped cells' point ranges in cell order, then their points tested in blocks of
  // cells on OpenMP's threads (core/parallel.h), each block's points kept in block order: the
  // same points in the same order on any number of threads.
  std::vector<std::pair<uint32_t, uint32_t>> ranges;
  for (int cx = c0.x(); cx <= c1.x(); ++cx) {
    for (int cy = c0.y(); cy <= c1.y(); ++cy) {
      for (int cz = c0.z(); cz <= c1.z(); ++cz) {
        const auto it = cells_.find(CubeKey(cx, cy, cz));
        if (it != cells_.end()) ranges.push_back(it->second);
      }
    }
  }
  // Each block of cells writes its points straight into its own stretch of the outputs, as long as
  // its cells hold points; the stretches are then moved together in block order.
  constexpr int64_t kCellsPerBlock = 16;
  const int64_t num_cells = static_cast<int64_t>(ranges.size());
  const int64_t num_blocks = NumBlocks(num_cells, kCellsPerBlock);
  std::vector<size_t> start(static_cast<size_t>(num_blocks) + 1, 0), kept(num_blocks, 0);
  for (int64_t b = 0; b < num_blocks; ++b) {
    size_t n = 0;
    for (int64_t c = b * kCellsPerBlock; c < std::min(num_cells, (b + 1) * kCellsPerBlock); ++c) {
      n += ranges[c].second - ranges[c].first;
    }
    start[b + 1] = start[b] + n;
  }
  const bool want_indices = map_indices != nullptr;
  points_in_cam->resize(start.back());
  if (want_indices) map_indices->resize(start.back());
  Eigen::Vector3f* out_points = points_in_cam->data();
  uint32_t* out_indices = want_indices ? map_indices->data() : nullptr;
  ForEachBlock(num_cells, kCellsPerBlock, [&](int64_t b, int64_t begin, int64_t end) {
    // Local copies, which the stores cannot alias: they stay in registers.
    const Eigen::Matrix3f rv = r_velo, rc = r_cam;
    const Eigen::Vector3f tv = t_velo, tc = t_cam;
    const float bx0 = x0, bx1 = x1, by0 = y0, by1 = y1, bz0 = z0, bz1 = z1;
    const Eigen::Vector3f* points = points_.data();
    const uint32_t* original = original_.data();
    Eigen::Vector3f* to_points = out_points + start[b];
    uint32_t* to_indices = out_indices != nullptr ? out_indices + start[b] : nullptr;
    size_t n = 0;
    for (int64_t c = begin; c < end; ++c) {
      for (uint32_t k = ranges[c].first; k < ranges[c].second; ++k) {
        const Eigen::Vector3f pv = rv * points[k] + tv;
        if (pv.x() < bx0 || pv.x() > bx1 || pv.y() < by0 || pv.y() > by1 || pv.z() < bz0 ||
            pv.z() > bz1) {
          continue;
        }
        to_points[n] = rc * points[k] + tc;
        if (to_indices != nullptr) to_indices[n] = original[k];
        ++n;
      }
    }
    kept[b] = n;
  });
  size_t total = 0;
  for (int64_t b = 0; b < num_blocks; ++b) {
    if (total != start[b]) {  // (moved down: the copy's target starts before its source)
      std::copy(out_points + start[b], out_points + start[b] + kept[b], out_points + total);
      if (want_indices) {
        std::copy(out_indices + start[b], out_indices + start[b] + kept[b], out_indices + total);
      }
    }
    total += kept[b];
  }
  points_in_cam->resize(total);
  if (want_indices) map_indices->resize(total);
}

}  // namespace lhmap
