// Building an LHMap: per frame, the N map points the LHMap network rates hottest (or N random
// visible ones, the paper's Table IV baseline); their union is the LHMap (docs/network.md). Or an
// edge layer: the visible points on the map's reflectance edges, for the edge alignment beside an
// LHMap (docs/maps.md).
#pragma once

#include <string>

#include "lhmap/core/lhmap_file.h"
#include "lhmap/nn/lhmap_net.h"
#include "lhmap/nn/training_data.h"

namespace lhmap::nn {

struct MakeLHMapOptions {
  std::string select = "network";  // network | random | edges
  int points_per_frame = 5000;
  int frame_step = 1;
  int seed = 1;  // random selection
  /// > 0: the union is cut to this many points (a point budget, e.g. a share of the voxel map):
  /// the network's selection keeps the points with the most heat summed over the frames that
  /// chose them, the random one a uniform random subset. 0: the whole union.
  int max_points = 0;
  /// > 0 (with max_points): the cut spreads over the map: the union's points are grouped in cubes
  /// of this edge, and every cube gives its first point (the hottest, or a random one) before any
  /// gives its second, and so on, so that the budget covers the map as evenly as the union does.
  /// 0: one ranking over the whole union.
  double spread_cell_m = 0.0;
  /// > 0 (select network): each frame keeps the same share of the visible points of every image
  /// tile of this many pixels a side (the frame's points_per_frame over its visible points), the
  /// hottest of each tile first, instead of the frame's hottest points wherever they lie; a point
  /// is then ranked for the cut by its best place in a tile over the frames (PlaceInImageTiles),
  /// so that a cut keeps the same share of every frame's tiles. 0: the network's top N a frame.
  int image_tile_px = 0;
  /// select edges: the points visible in some frame whose intensity differs from a neighbour's
  /// within edge_radius_m by more than edge_intensity_step (IntensityContrast), ranked by that
  /// difference for the cut (points_per_frame is not used).
  double edge_radius_m = 0.2;
  double edge_intensity_step = 0.15;  // edge_alignment.intensity_step

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("select", select);
    v("points_per_frame", points_per_frame);
    v("frame_step", frame_step);
    v("seed", seed);
    v("max_points", max_points);
    v("spread_cell_m", spread_cell_m);
    v("image_tile_px", image_tile_px);
    v("edge_radius_m", edge_radius_m);
    v("edge_intensity_step", edge_intensity_step);
  }
  void Check() const;
};

/// The indices i with keep[i] (ascending), cut to `max_points` when there are more (0: no cut): by
/// `rank`, highest first, or with `cell_m` > 0 by each point's place in its cube of that edge
/// first (0 for the cube's highest rank) and then by rank (MakeLHMapOptions::spread_cell_m).
/// Throws std::invalid_argument unless rank and keep hold one value per map point.
std::vector<uint32_t> CutLHMapToBudget(const std::vector<double>& rank,
                                       const std::vector<uint8_t>& keep, int max_points,
                                       const PointMap& map, double cell_m);

/// Each pixel's place in its image tile of `tile_px` pixels a side among the tile's visible pixels
/// (`visible` > 0) by `heat` (CV_32F, the same size), hottest first: (k + 0.5) / n for the k-th of
/// the tile's n visible pixels (ties by row, then column; a NaN heat as the coldest), so that the
/// pixels placed below a share s are about s of every tile's. Not visible pixels get 1 or more
/// (never kept). Throws std::invalid_argument unless heat and visible are CV_32F of one size and
/// tile_px >= 1.
cv::Mat PlaceInImageTiles(const cv::Mat& heat, const cv::Mat& visible, int tile_px);

/// Runs the selection over every frame of the sequence at the ground-truth pose (no perturbation,
/// so the result does not depend on a random draw) and returns the union, de-duplicated by source
/// map point, cut to options.max_points when set. `checkpoint` is an LHMapNet checkpoint of
/// `lhmap` + `network` (unused for random).
LHMapFile MakeLHMap(const SequenceSamples& samples, const std::string& checkpoint,
                    const LHMapNetOptions& lhmap, const PoseNetOptions& network,
                    const MakeLHMapOptions& options, bool progress);

}  // namespace lhmap::nn
