// make-lhmap on the tiny simulated sequence: random and network selection, the LHMap file.
#include "lhmap/nn/make_lhmap.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>

#include "lhmap/core/io.h"
#include "nn_test_util.h"
#include "test_util.h"

namespace lhmap::nn {
namespace {

TEST(MakeLHMap, RandomAndNetworkSelectionsAreSubsetsOfTheMapAndRoundTrip) {
  test::TempDir dir;
  test::SimulateTiny(dir.path(), 3);
  const SequenceSamples samples(dir.path(), "00", "", test::TinySampleOptions(0.0, 0.0));
  MakeLHMapOptions o;
  o.select = "random";
  o.points_per_frame = 300;
  const LHMapFile random =
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false);
  ASSERT_GT(random.points.size(), 300u);
  EXPECT_LE(random.points.size(), 3u * 300u);
  EXPECT_EQ(random.source_points, samples.map().size());
  for (size_t i = 0; i < random.points.size(); ++i) {
    ASSERT_EQ(random.points.points[i], samples.map().points[random.source_index[i]]);
  }
  WriteLHMap(dir / "a.lhmap", random);
  const LHMapFile read = ReadLHMap(dir / "a.lhmap");
  EXPECT_EQ(read.points.size(), random.points.size());
  EXPECT_EQ(read.source_index, random.source_index);
  EXPECT_EQ(read.selection, "random");
  EXPECT_EQ(read.points_per_frame, 300u);

  // The network selection with an (untrained) LHMap network checkpoint.
  LHMapNetOptions l = test::TinyLHMapNetOptions();
  l.top_n = 300;
  LHMapNet net(l, test::TinyPoseNetOptions());
  SaveModuleCheckpoint(dir / "net.ckpt", *net, LHMapNetIdentity(l, test::TinyPoseNetOptions()), 0);
  o.select = "network";
  const LHMapFile network =
      MakeLHMap(samples, dir / "net.ckpt", l, test::TinyPoseNetOptions(), o, false);
  ASSERT_GT(network.points.size(), 300u);
  EXPECT_LE(network.points.size(), 3u * 300u);
  // A point budget cuts either union to exactly that many of its own points.
  const auto in_union = [](const LHMapFile& cut, const LHMapFile& all) {
    return std::includes(all.source_index.begin(), all.source_index.end(), cut.source_index.begin(),
                         cut.source_index.end());
  };
  o.max_points = 250;
  const LHMapFile network_cut =
      MakeLHMap(samples, dir / "net.ckpt", l, test::TinyPoseNetOptions(), o, false);
  EXPECT_EQ(network_cut.points.size(), 250u);
  EXPECT_TRUE(in_union(network_cut, network));
  o.select = "random";
  const LHMapFile random_cut =
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false);
  EXPECT_EQ(random_cut.points.size(), 250u);
  EXPECT_TRUE(in_union(random_cut, random));
  o.max_points = 100000;  // more than the union holds: the whole union
  EXPECT_EQ(
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false).source_index,
      random.source_index);
  o.max_points = -1;
  EXPECT_THROW(MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false),
               std::invalid_argument);
  o.max_points = 0;
  o.select = "network";
  // A PoseNet checkpoint is not an LHMap network's.
  PoseNet pose(test::TinyPoseNetOptions());
  SaveCheckpoint(dir / "pose.ckpt", pose, 0);
  EXPECT_THROW(MakeLHMap(samples, dir / "pose.ckpt", l, test::TinyPoseNetOptions(), o, false),
               FileError);
  // Bad LHMap files.
  const std::string bytes = ReadTextFile(dir / "a.lhmap");
  test::WriteText(dir / "cut.lhmap", bytes.substr(0, bytes.size() - 7));
  EXPECT_THROW(ReadLHMap(dir / "cut.lhmap"), FileError);
  test::WriteText(dir / "bad.lhmap", "not an lhmap");
  EXPECT_THROW(ReadLHMap(dir / "bad.lhmap"), FileError);
  EXPECT_THROW(ReadLHMap(dir / "none.lhmap"), FileError);
}

// select edges: the visible points whose intensity steps by more than edge_intensity_step within
// edge_radius_m, every one of them, and cut to a budget the strongest steps first.
TEST(MakeLHMap, AnEdgeLayerKeepsTheVisiblePointsOnReflectanceEdges) {
  test::TempDir dir;
  test::SimulateTiny(dir.path(), 3);
  const SequenceSamples samples(dir.path(), "00", "", test::TinySampleOptions(0.0, 0.0));
  MakeLHMapOptions o;
  o.select = "random";  // every visible point: the union the edge layer is drawn from
  o.points_per_frame = 1000000;
  const LHMapFile visible =
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false);
  o.select = "edges";
  const LHMapFile edges =
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false);
  EXPECT_EQ(edges.selection, "edges");
  EXPECT_EQ(edges.points_per_frame, 0u);
  const std::vector<float> contrast = IntensityContrast(samples.map(), o.edge_radius_m);
  size_t expected = 0;
  for (uint32_t i : visible.source_index) expected += contrast[i] > o.edge_intensity_step;
  ASSERT_GT(expected, 50u);                    // the tiny world has reflectance edges
  EXPECT_LT(expected, visible.points.size());  // and points away from them
  ASSERT_EQ(edges.points.size(), expected);
  EXPECT_TRUE(std::includes(visible.source_index.begin(), visible.source_index.end(),
                            edges.source_index.begin(), edges.source_index.end()));
  float weakest = 1.0f;
  for (uint32_t i : edges.source_index) weakest = std::min(weakest, contrast[i]);
  EXPECT_GT(weakest, o.edge_intensity_step);
  // Cut to a budget: the strongest steps.
  o.max_points = static_cast<int>(expected / 2);
  const LHMapFile cut =
      MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false);
  ASSERT_EQ(cut.points.size(), expected / 2);
  float weakest_kept = 1.0f, strongest_dropped = 0.0f;
  for (uint32_t i : edges.source_index) {
    if (std::binary_search(cut.source_index.begin(), cut.source_index.end(), i)) {
      weakest_kept = std::min(weakest_kept, contrast[i]);
    } else {
      strongest_dropped = std::max(strongest_dropped, contrast[i]);
    }
  }
  EXPECT_GE(weakest_kept, strongest_dropped);
  o.edge_radius_m = 0.0;
  EXPECT_THROW(MakeLHMap(samples, "", LHMapNetOptions(), test::TinyPoseNetOptions(), o, false),
               std::invalid_argument);
}

// Places in image tiles: the k-th hottest of a tile's n visible pixels is placed at (k + 0.5) / n,
// so that keeping the places below a share keeps that share of every tile, however hot the tile.
TEST(PlaceInImageTiles, PlacesEachTilesPixelsByHeatWithinTheTile) {
  constexpr float kExact = 1e-6f;
  cv::Mat heat(4, 4, CV_32F), visible(4, 4, CV_32F, cv::Scalar(1.0f));
  for (int i = 0; i < 16; ++i) heat.at<float>(i / 4, i % 4) = static_cast<float>(i);
  visible.at<float>(0, 0) = 0.0f;  // the top-left tile has 3 visible pixels
  const cv::Mat place = PlaceInImageTiles(heat, visible, 2);
  EXPECT_GE(place.at<float>(0, 0), 1.0f);                // not visible: never kept
  EXPECT_NEAR(place.at<float>(1, 1), 0.5f / 3, kExact);  // the tile's hottest (heat 5)
  EXPECT_NEAR(place.at<float>(1, 0), 1.5f / 3, kExact);
  EXPECT_NEAR(place.at<float>(0, 1), 2.5f / 3, kExact);
  EXPECT_NEAR(place.at<float>(3, 3), 0.125f, kExact);  // the bottom-right tile: 15, 14, 11, 10
  EXPECT_NEAR(place.at<float>(3, 2), 0.375f, kExact);
  EXPECT_NEAR(place.at<float>(2, 3), 0.625f, kExact);
  EXPECT_NEAR(place.at<float>(2, 2), 0.875f, kExact);
  // A NaN heat is placed as the coldest of its tile; the others keep their order.
  heat.at<float>(2, 2) = std::numeric_limits<float>::quiet_NaN();  // the tile's first pixel
  const cv::Mat with_nan = PlaceInImageTiles(heat, visible, 2);
  EXPECT_NEAR(with_nan.at<float>(2, 2), 0.875f, kExact);
  EXPECT_NEAR(with_nan.at<float>(3, 3), 0.125f, kExact);
  EXPECT_NEAR(with_nan.at<float>(2, 3), 0.625f, kExact);

  // A heat that rises to the right: the global top half would all lie in the right half; by
  // tiles every 8 x 8 tile keeps half of its visible pixels, its hottest.
  cv::Mat ramp(16, 32, CV_32F), all(16, 32, CV_32F, cv::Scalar(1.0f));
  for (int y = 0; y < ramp.rows; ++y) {
    for (int x = 0; x < ramp.cols; ++x) ramp.at<float>(y, x) = static_cast<float>(x + 0.01 * y);
  }
  const cv::Mat ramp_place = PlaceInImageTiles(ramp, all, 8);
  for (int ty = 0; ty < 2; ++ty) {
    for (int tx = 0; tx < 4; ++tx) {
      const cv::Mat tile = ramp_place(cv::Rect(8 * tx, 8 * ty, 8, 8));
      EXPECT_EQ(cv::countNonZero(tile < 0.5f), 32) << "tile " << tx << ", " << ty;
      EXPECT_EQ(cv::countNonZero(tile(cv::Rect(4, 0, 4, 8)) < 0.5f), 32);  // its hotter half
    }
  }
  // A partial tile at the image's edge is a tile of its own pixels.
  const cv::Mat edge_place = PlaceInImageTiles(ramp, all, 12);
  EXPECT_NEAR(edge_place.at<float>(15, 31), 0.5f / (4 * 8), kExact);
  EXPECT_THROW(PlaceInImageTiles(ramp, visible, 8), std::invalid_argument);
  EXPECT_THROW(PlaceInImageTiles(ramp, all, 0), std::invalid_argument);
}

// The network's selection by image tiles keeps about points_per_frame a frame, cut to a budget
// by the best place, and is not the network's top N (which it would be if the option were lost).
TEST(MakeLHMap, ANetworkSelectionByImageTilesKeepsItsShareOfEveryTile) {
  test::TempDir dir;
  test::SimulateTiny(dir.path(), 3);
  const SequenceSamples samples(dir.path(), "00", "", test::TinySampleOptions(0.0, 0.0));
  LHMapNetOptions l = test::TinyLHMapNetOptions();
  LHMapNet net(l, test::TinyPoseNetOptions());
  SaveModuleCheckpoint(dir / "net.ckpt", *net, LHMapNetIdentity(l, test::TinyPoseNetOptions()), 0);
  MakeLHMapOptions o;
  o.select = "network";
  o.points_per_frame = 300;
  o.frame_step = 3;  // one frame: its selection is the union
  const auto make = [&] {
    return MakeLHMap(samples, dir / "net.ckpt", l, test::TinyPoseNetOptions(), o, false);
  };
  const LHMapFile top_n = make();
  o.image_tile_px = 16;
  const LHMapFile tiled = make();
  EXPECT_EQ(top_n.points.size(), 300u);
  // Each tile keeps round(share * n) of its n pixels: near 300 in all.
  EXPECT_NEAR(static_cast<double>(tiled.points.size()), 300.0, 30.0);
  EXPECT_NE(tiled.source_index, top_n.source_index);
  o.frame_step = 1;
  const LHMapFile all = make();
  o.max_points = 200;
  const LHMapFile cut = make();
  EXPECT_EQ(cut.points.size(), 200u);
  EXPECT_TRUE(std::includes(all.source_index.begin(), all.source_index.end(),
                            cut.source_index.begin(), cut.source_index.end()));
  o.image_tile_px = -1;
  EXPECT_THROW(make(), std::invalid_argument);
}

// The budget's cut: by rank alone it keeps the hottest cluster; spread over cubes it takes each
// cube's hottest before any cube's second, so a cold cluster far away keeps its share.
TEST(CutLHMapToBudget, SpreadsTheBudgetOverTheMapsCubes) {
  PointMap map;
  std::vector<double> rank;
  for (int i = 0; i < 100; ++i) {  // a hot cluster within one 10 m cube
    map.points.emplace_back(1.0f + 0.05f * i, 1.0f, 1.0f);
    rank.push_back(10.0 + i);
  }
  for (int i = 0; i < 10; ++i) {  // a cold one 50 m away, at negative coordinates
    map.points.emplace_back(-49.0f - 0.1f * i, -1.0f, -1.0f);
    rank.push_back(1.0 + i);
  }
  map.intensity.assign(map.points.size(), 0.0f);
  std::vector<uint8_t> keep(map.points.size(), 1);
  keep[5] = 0;  // not in the union: never kept
  auto cold = [](const std::vector<uint32_t>& kept) {
    return std::count_if(kept.begin(), kept.end(), [](uint32_t i) { return i >= 100; });
  };
  const std::vector<uint32_t> by_rank = CutLHMapToBudget(rank, keep, 20, map, 0.0);
  ASSERT_EQ(by_rank.size(), 20u);
  EXPECT_EQ(cold(by_rank), 0);
  EXPECT_EQ(by_rank.front(), 80u);  // the 20 hottest: 80 .. 99, ascending
  const std::vector<uint32_t> spread = CutLHMapToBudget(rank, keep, 20, map, 10.0);
  ASSERT_EQ(spread.size(), 20u);
  EXPECT_EQ(cold(spread), 10);
  EXPECT_TRUE(std::is_sorted(spread.begin(), spread.end()));
  EXPECT_EQ(spread[0], 90u);  // the hot cube's 10 hottest
  // Within the budget nothing is cut, and the skipped point stays out.
  const std::vector<uint32_t> all = CutLHMapToBudget(rank, keep, 0, map, 10.0);
  EXPECT_EQ(all.size(), map.points.size() - 1);
  EXPECT_EQ(std::count(all.begin(), all.end(), 5u), 0);
  rank.pop_back();
  EXPECT_THROW(CutLHMapToBudget(rank, keep, 20, map, 10.0), std::invalid_argument);
}

}  // namespace
}  // namespace lhmap::nn
