#include "lhmap/nn/make_lhmap.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <unordered_map>

#include "lhmap/core/config.h"
#include "lhmap/core/progress.h"
#include "lhmap/nn/tensor_image.h"

namespace lhmap::nn {

void MakeLHMapOptions::Check() const {
  CheckOneOf("select", select, {"network", "random", "edges"});
  CheckInRange("points_per_frame", points_per_frame, 1, 1e7);
  CheckInRange("frame_step", frame_step, 1, 1e6);
  CheckInRange("max_points", max_points, 0, 2e9);
  CheckInRange("spread_cell_m", spread_cell_m, 0.0, 1e4);
  CheckInRange("image_tile_px", image_tile_px, 0, 1e4);
  CheckInRange("edge_radius_m", edge_radius_m, 1e-3, 10.0);
  CheckInRange("edge_intensity_step", edge_intensity_step, 0.0, 1.0);
}

namespace {

// A CV_32F view of the [H, W] plane of a [1, 1, H, W] network output (kept alive by the tensor).
cv::Mat PlaneOf(const torch::Tensor& plane) {
  return cv::Mat(static_cast<int>(plane.size(0)), static_cast<int>(plane.size(1)), CV_32F,
                 plane.data_ptr<float>());
}

// One frame's selection: the pixels of `m` the network rates hottest (with their heat), or random
// visible ones (heat 0), or with points_per_frame < 0 every visible one. With tile_px > 0 the
// network's choice is the same share of every image tile (MakeLHMapOptions::image_tile_px), each
// pixel given 1 - its place in its tile.
std::vector<std::pair<cv::Point, float>> SelectInFrame(const MappingSample& m, LHMapNet& net,
                                                       int points_per_frame, int tile_px,
                                                       std::mt19937_64& rng) {
  std::vector<std::pair<cv::Point, float>> selected;
  // The visible pixels: the random selection's candidates and the tiles' share (the network's top
  // N needs neither).
  std::vector<cv::Point> visible;
  if (!net || tile_px > 0) cv::findNonZero(m.both_visible > 0, visible);
  if (!net) {
    if (points_per_frame >= 0) {
      std::shuffle(visible.begin(), visible.end(), rng);
      visible.resize(std::min<size_t>(visible.size(), points_per_frame));
    }
    for (const cv::Point& p : visible) selected.emplace_back(p, 0.0f);
    return selected;
  }
  torch::NoGradGuard no_grad;
  const LHMapNetOutput out =
      net->forward(ImageToChw(m.base.rgb).unsqueeze(0), ImageToChw(m.base.depth).unsqueeze(0),
                   ImageToChw(m.gt_depth).unsqueeze(0), ImageToChw(m.both_visible).unsqueeze(0),
                   ImageToChw(m.gt_to_init).unsqueeze(0));
  const torch::Tensor score = out.score[0][0].contiguous();
  const cv::Mat heat = PlaneOf(score);
  if (tile_px > 0) {
    const cv::Mat place = PlaceInImageTiles(heat, m.both_visible, tile_px);
    const double share =
        visible.empty() ? 0.0 : static_cast<double>(points_per_frame) / visible.size();
    for (const cv::Point& p : visible) {
      const float q = place.at<float>(p);
      if (q < share) selected.emplace_back(p, 1.0f - q);
    }
    return selected;
  }
  const torch::Tensor mask = out.selected_gt[0][0].contiguous();
  std::vector<cv::Point> pixels;
  cv::findNonZero(PlaneOf(mask) > 0, pixels);
  for (const cv::Point& p : pixels) selected.emplace_back(p, heat.at<float>(p));
  return selected;
}

// Each kept point's place in its cube of edge `cell_m` by `rank` (0 for the cube's highest), so
// that ordering by it first spreads a cut over the cubes.
std::vector<double> PlaceInCell(const std::vector<uint32_t>& kept, const std::vector<double>& rank,
                                const PointMap& map, double cell_m) {
  std::unordered_map<int64_t, std::vector<uint32_t>> cells;
  for (uint32_t i : kept) cells[CubeKeyOf(map.points[i], cell_m)].push_back(i);
  std::vector<double> place(map.size(), 0.0);
  for (auto& [key, members] : cells) {
    std::sort(members.begin(), members.end(),
              [&](uint32_t a, uint32_t b) { return rank[a] > rank[b]; });
    for (size_t k = 0; k < members.size(); ++k) place[members[k]] = static_cast<double>(k);
  }
  return place;
}

}  // namespace

cv::Mat PlaceInImageTiles(const cv::Mat& heat, const cv::Mat& visible, int tile_px) {
  if (heat.type() != CV_32F || visible.type() != CV_32F || heat.size() != visible.size() ||
      tile_px < 1) {
    throw std::invalid_argument(
        "PlaceInImageTiles: heat and visible must be CV_32F of one size, tile_px >= 1");
  }
  cv::Mat place(heat.size(), CV_32F, cv::Scalar(1.0f));
  std::vector<cv::Point> members;
  for (int y0 = 0; y0 < heat.rows; y0 += tile_px) {
    for (int x0 = 0; x0 < heat.cols; x0 += tile_px) {
      members.clear();
      for (int y = y0; y < std::min(y0 + tile_px, heat.rows); ++y) {
        for (int x = x0; x < std::min(x0 + tile_px, heat.cols); ++x) {
          if (visible.at<float>(y, x) > 0.0f) members.emplace_back(x, y);
        }
      }
      // Hottest first, a NaN heat last; equal heat in row-major order (the members' order).
      const auto heat_of = [&](const cv::Point& p) {
        const float h = heat.at<float>(p);
        return std::isnan(h) ? -std::numeric_limits<float>::infinity() : h;
      };
      std::stable_sort(members.begin(), members.end(), [&](const cv::Point& a, const cv::Point& b) {
        return heat_of(a) > heat_of(b);
      });
      const double n = static_cast<double>(members.size());
      for (size_t k = 0; k < members.size(); ++k) {
        place.at<float>(members[k]) = static_cast<float>((k + 0.5) / n);
      }
    }
  }
  return place;
}

std::vector<uint32_t> CutLHMapToBudget(const std::vector<double>& rank,
                                       const std::vector<uint8_t>& keep, int max_points,
                                       const PointMap& map, double cell_m) {
  if (rank.size() != map.size() || keep.size() != map.size()) {
    throw std::invalid_argument(
        "CutLHMapToBudget: rank and keep must hold one value per map point");
  }
  std::vector<uint32_t> kept;
  for (size_t i = 0; i < keep.size(); ++i) {
    if (keep[i]) kept.push_back(static_cast<uint32_t>(i));
  }
  if (max_points > 0 && kept.size() > static_cast<size_t>(max_points)) {
    const std::vector<double> place =
        cell_m > 0.0 ? PlaceInCell(kept, rank, map, cell_m) : std::vector<double>(map.size(), 0.0);
    std::nth_element(kept.begin(), kept.begin() + max_points, kept.end(),
                     [&](uint32_t a, uint32_t b) {
                       return place[a] != place[b] ? place[a] < place[b] : rank[a] > rank[b];
                     });
    kept.resize(max_points);
    std::sort(kept.begin(), kept.end());
  }
  return kept;
}

LHMapFile MakeLHMap(const SequenceSamples& samples, const std::string& checkpoint,
                    const LHMapNetOptions& lhmap, const PoseNetOptions& network,
                    const MakeLHMapOptions& o, bool progress) {
  o.Check();
  const bool random = o.select == "random";
  const bool edges = o.select == "edges";
  LHMapNet net{nullptr};
  if (!random && !edges) {
    LHMapNetOptions with_n = lhmap;
    with_n.top_n = o.points_per_frame;
    net = LHMapNet(with_n, network);
    LoadModuleCheckpoint(checkpoint, *net, LHMapNetIdentity(with_n, network));
    net->eval();
  }
  const PointMap& map = samples.map();
  std::vector<uint8_t> keep(map.size(), 0);
  std::vector<double> rank(map.size(), 0.0);  // the cut's rank (summed heat, or best tile place)
  const size_t frames = (samples.size() + o.frame_step - 1) / o.frame_step;
  ProgressBar bar("make-lhmap " + samples.sequence().sequence(), frames, progress);
  size_t done = 0;
  for (size_t f = 0; f < samples.size(); f += o.frame_step) {
    std::mt19937_64 rng(static_cast<uint64_t>(o.seed) * 1000003u + f);
    const MappingSample m = samples.BuildMapping(f, rng);
    const auto selected =
        SelectInFrame(m, net, edges ? -1 : o.points_per_frame, o.image_tile_px, rng);
    for (const auto& [p, value] : selected) {
      const int32_t id = m.gt_map_index.at<int32_t>(p);
      if (id < 0) continue;
      keep[id] = 1;
      // Summed heat; per tile, the best place over the frames (1 - place, so highest first).
      rank[id] = o.image_tile_px > 0 ? std::max<double>(rank[id], value) : rank[id] + value;
    }
    bar.Update(++done);
  }
  bar.Finish();
  if (random) {  // a uniform random subset of the union
    std::mt19937_64 rng(static_cast<uint64_t>(o.seed) * 7919u + 1);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    for (double& r : rank) r = uniform(rng);
  }
  if (edges) {  // the visible points on reflectance edges, the strongest first
    const std::vector<float> contrast = IntensityContrast(map, o.edge_radius_m);
    for (size_t i = 0; i < map.size(); ++i) {
      rank[i] = contrast[i];
      keep[i] = keep[i] && contrast[i] > o.edge_intensity_step;
    }
  }
  LHMapFile out;
  out.source_points = map.size();
  out.points_per_frame = edges ? 0u : static_cast<uint32_t>(o.points_per_frame);
  out.selection = o.select;
  for (uint32_t i : CutLHMapToBudget(rank, keep, o.max_points, map, o.spread_cell_m)) {
    out.points.points.push_back(map.points[i]);
    out.points.intensity.push_back(map.intensity[i]);
    out.source_index.push_back(i);
  }
  return out;
}

}  // namespace lhmap::nn
