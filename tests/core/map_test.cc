// Projection, z-buffer, occlusion filter, crop, PCD files and map building.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>
#include <unordered_set>

#include "lhmap/core/config.h"
#include "lhmap/core/parallel.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"
#include "lhmap/mapping/map_build.h"
#include "lhmap/sim/simulator.h"
#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kMinMapScoreRatio = 1.1;  // map projection: GT over perturbed alignment score
constexpr int kPerturbations = 8;
// A point whose four maxima sum to within this of the threshold may go either way (float sums).
constexpr double kOcclusionTieTolerance = 1e-4;

const PinholeCamera kCamera(100.0, 100.0, 50.0, 40.0, 100, 80);

ProjectionOptions NoOcclusion() {
  ProjectionOptions o;
  o.occlusion_filter = false;
  return o;
}

TEST(CubeKey, FloorsEachAxisAndKeepsNegativeCubesApart) {
  EXPECT_EQ(CubeKeyOf(Eigen::Vector3f(-0.5f, 0.2f, 3.9f), 2.0), CubeKey(-1, 0, 1));
  EXPECT_EQ(CubeKeyOf(Eigen::Vector3f(4.0f, -4.0f, -0.0f), 2.0), CubeKey(2, -2, 0));
  std::set<int64_t> keys;
  for (int x = -2; x <= 1; ++x) {
    for (int y = -2; y <= 1; ++y) {
      for (int z = -2; z <= 1; ++z) keys.insert(CubeKey(x, y, z));
    }
  }
  EXPECT_EQ(keys.size(), 64u);
}

TEST(Projection, HandComputedPixelDepthAndIndex) {
  // (1, 0.5, 10): u = 100 * 0.1 + 50 = 60, v = 100 * 0.05 + 40 = 45.
  // (-2.04, -1.96, 4): u = -51 + 50 = -1 -> outside; (0.2, 0.1, 2) -> (60, 45) too, nearer.
  const std::vector<Eigen::Vector3f> pts = {
      {1.0f, 0.5f, 10.0f}, {-2.04f, -1.96f, 4.0f}, {0.0f, 0.0f, -3.0f}, {0.0149f, 0.0f, 1.0f}};
  const DepthImage d = ProjectPoints(pts, kCamera, NoOcclusion());
  EXPECT_FLOAT_EQ(d.depth_m.at<float>(45, 60), 10.0f);
  EXPECT_EQ(d.index.at<int32_t>(45, 60), 0);
  // 0.0149 m at 1 m: u = 51.49 -> pixel 51 (round to nearest; centres at integers).
  EXPECT_FLOAT_EQ(d.depth_m.at<float>(40, 51), 1.0f);
  EXPECT_EQ(d.index.at<int32_t>(40, 51), 3);
  EXPECT_EQ(d.occupied.size(), 2u);  // behind the camera and outside the image are dropped
}

TEST(Projection, ZBufferKeepsTheNearestPoint) {
  const std::vector<Eigen::Vector3f> pts = {
      {1.0f, 0.5f, 10.0f}, {0.5f, 0.25f, 5.0f}, {2.0f, 1.0f, 20.0f}};
  const DepthImage d = ProjectPoints(pts, kCamera, NoOcclusion());
  EXPECT_FLOAT_EQ(d.depth_m.at<float>(45, 60), 5.0f);
  EXPECT_EQ(d.index.at<int32_t>(45, 60), 1);
  EXPECT_EQ(d.occupied.size(), 1u);
}

TEST(Projection, OcclusionFilterHidesAPointBehindAWallAndKeepsOneInFront) {
  // A sparse wall at 10 m (a point every 2 pixels), a point 20 m away seen through a gap, and a
  // point 5 m away in front of the wall.
  std::vector<Eigen::Vector3f> pts;
  for (int v = 20; v <= 60; v += 2) {
    for (int u = 30; u <= 70; u += 2) {
      pts.push_back(kCamera.BackProject({static_cast<double>(u), static_cast<double>(v)}, 10.0)
                        .cast<float>());
    }
  }
  const Eigen::Vector3f behind = kCamera.BackProject({51.0, 41.0}, 20.0).cast<float>();
  const Eigen::Vector3f front = kCamera.BackProject({47.0, 37.0}, 5.0).cast<float>();
  pts.push_back(behind);
  pts.push_back(front);
  const DepthImage without = ProjectPoints(pts, kCamera, NoOcclusion());
  EXPECT_FLOAT_EQ(without.depth_m.at<float>(41, 51), 20.0f);  // the z-buffer alone keeps it
  const DepthImage with = ProjectPoints(pts, kCamera, ProjectionOptions());
  EXPECT_FLOAT_EQ(with.depth_m.at<float>(41, 51), 0.0f);  // hidden
  EXPECT_EQ(with.index.at<int32_t>(41, 51), -1);
  EXPECT_FLOAT_EQ(with.depth_m.at<float>(37, 47), 5.0f);   // in front: kept
  EXPECT_FLOAT_EQ(with.depth_m.at<float>(40, 50), 10.0f);  // the wall itself: kept
}

TEST(Projection, OcclusionWindowsEndAtTheirRadius) {
  // v at 20 m; near points (5 m) on every pixel of its (2r+1)^2 window but one quadrant's, which
  // holds farther points (40 m), and on the column and row just outside that quadrant: v is
  // visible (that quadrant's maximum is <= 0). One near point inside that quadrant hides it.
  const cv::Point v_px(50, 40);
  for (const int r : {2, 5, 6}) {
    for (const auto& [sx, sy] : {std::pair{1, 1}, {1, -1}, {-1, 1}, {-1, -1}}) {
      auto at = [&](int dx, int dy, double depth) -> Eigen::Vector3f {
        return kCamera.BackProject({v_px.x + dx + 0.0, v_px.y + dy + 0.0}, depth).cast<float>();
      };
      std::vector<Eigen::Vector3f> pts = {at(0, 0, 20.0)};
      for (int dy = -r - 1; dy <= r + 1; ++dy) {
        for (int dx = -r - 1; dx <= r + 1; ++dx) {
          const bool in_open =
              sx * dx >= 0 && sy * dy >= 0 && std::abs(dx) <= r && std::abs(dy) <= r;
          if (!(dx == 0 && dy == 0)) pts.push_back(at(dx, dy, in_open ? 40.0 : 5.0));
        }
      }
      ProjectionOptions o;
      o.occlusion_radius_px = r;
      const DepthImage kept = ProjectPoints(pts, kCamera, o);
      EXPECT_EQ(kept.index.at<int32_t>(v_px), 0) << "r " << r << " quadrant " << sx << sy;
      pts.push_back(at(sx * r, sy * r, 5.0));  // a near point at the open quadrant's corner
      const DepthImage hidden = ProjectPoints(pts, kCamera, o);
      EXPECT_EQ(hidden.index.at<int32_t>(v_px), -1) << "r " << r << " quadrant " << sx << sy;
    }
  }
}

// CMRNet's occlusion test written out literally (docs/conventions.md): the filter's shortcuts must
// not change which points it hides.
std::set<int> ReferenceHidden(const DepthImage& zbuffer, const std::vector<Eigen::Vector3f>& pts,
                              int r, double threshold, std::set<int>* ties) {
  const int w = zbuffer.depth_m.cols, h = zbuffer.depth_m.rows;
  std::set<int> hidden;
  for (const cv::Point& p : zbuffer.occupied) {
    const Eigen::Vector3d v = pts[zbuffer.index.at<int32_t>(p)].cast<double>();
    double sum = 0.0;
    for (const auto& [sx, sy] : {std::pair{1, 1}, {1, -1}, {-1, 1}, {-1, -1}}) {
      double best = -1.0;
      for (int dy = 0; dy <= r; ++dy) {
        for (int dx = 0; dx <= r; ++dx) {
          const int x = p.x + sx * dx, y = p.y + sy * dy;
          if ((dx == 0 && dy == 0) || x < 0 || y < 0 || x >= w || y >= h) continue;
          const int i = zbuffer.index.at<int32_t>(y, x);
          if (i < 0) continue;
          const Eigen::Vector3d d = pts[i].cast<double>() - v;
          if (d.norm() > 0.0) best = std::max(best, d.normalized().dot(-v.normalized()));
        }
      }
      sum += best;
    }
    const int id = p.y * w + p.x;
    if (sum >= threshold) hidden.insert(id);
    if (std::abs(sum - threshold) < kOcclusionTieTolerance) ties->insert(id);
  }
  return hidden;
}

// Points hidden by the filter but not by the definition, or the other way round (ties aside),
// for each (radius, threshold).
void ExpectTheLiteralDefinition(const std::vector<Eigen::Vector3f>& pts,
                                const PinholeCamera& camera,
                                const std::vector<std::pair<int, double>>& settings,
                                const std::string& scene) {
  const DepthImage zbuffer = ProjectPoints(pts, camera, NoOcclusion());
  for (const auto& [radius, threshold] : settings) {
    ProjectionOptions o;
    o.occlusion_radius_px = radius;
    o.occlusion_threshold = threshold;
    const DepthImage filtered = ProjectPoints(pts, camera, o);
    std::set<int> ties;
    const std::set<int> expected = ReferenceHidden(zbuffer, pts, radius, threshold, &ties);
    int mismatches = 0;
    for (const cv::Point& p : zbuffer.occupied) {
      const int id = p.y * camera.width + p.x;
      const bool hidden = filtered.index.at<int32_t>(p) < 0;
      if (hidden != (expected.count(id) > 0) && !ties.count(id)) ++mismatches;
    }
    EXPECT_EQ(mismatches, 0) << scene << " radius " << radius << " threshold " << threshold << " ("
                             << expected.size() << " of " << zbuffer.occupied.size() << " hidden)";
    EXPECT_GT(expected.size(), 0u) << scene;
    EXPECT_LT(expected.size(), zbuffer.occupied.size()) << scene;
  }
}

TEST(Projection, OcclusionFilterMatchesTheLiteralDefinition) {
  // Seeded scenes: tilted planes at several depths (partly sparse) and loose points, so that
  // every case occurs: hidden behind a surface, seen through gaps, on a grazing road, alone.
  for (int seed = 0; seed < 6; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<Eigen::Vector3f> pts;
    for (int plane = 0; plane < 4; ++plane) {
      const double depth = 4.0 + 30.0 * unit(rng), tilt = unit(rng) - 0.5, keep = unit(rng);
      const int u0 = static_cast<int>(90 * unit(rng)), v0 = static_cast<int>(70 * unit(rng));
      for (int v = v0; v < std::min(80, v0 + 40); ++v) {
        for (int u = u0; u < std::min(100, u0 + 50); ++u) {
          if (unit(rng) > keep) continue;
          pts.push_back(
              kCamera
                  .BackProject({u + 0.3 * unit(rng), v + 0.3 * unit(rng)}, depth + tilt * (v - v0))
                  .cast<float>());
        }
      }
    }
    for (int k = 0; k < 1500; ++k) {
      pts.push_back(kCamera.BackProject({100 * unit(rng), 80 * unit(rng)}, 2.0 + 60.0 * unit(rng))
                        .cast<float>());
    }
    ExpectTheLiteralDefinition(pts, kCamera, {{5, 3.0}, {5, 3.5}, {2, 3.0}, {5, 2.0}, {12, 3.0}},
                               "seed " + std::to_string(seed));
  }
}

TEST(Projection, OcclusionFilterMatchesTheLiteralDefinitionOnASparseWideImage) {
  // An LHMap-like input: a few percent of the pixels of a wide image (several bitmap words per
  // row, windows across word boundaries and image edges), most windows with empty quadrants, a
  // sparse wall in front of farther points.
  const PinholeCamera camera(150.0, 150.0, 150.0, 30.0, 300, 60);
  for (int seed = 0; seed < 4; ++seed) {
    std::mt19937 rng(100 + seed);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    std::vector<Eigen::Vector3f> pts;
    for (int k = 0; k < 300; ++k) {
      const double u = 300 * unit(rng), v = 60 * unit(rng);
      const bool wall = u > 100 && u < 220;
      pts.push_back(camera.BackProject({u, v}, wall ? 8.0 + 0.01 * u : 10.0 + 50.0 * unit(rng))
                        .cast<float>());
    }
    for (int k = 0; k < 200; ++k) {  // farther points behind the wall
      pts.push_back(
          camera.BackProject({100 + 120 * unit(rng), 60 * unit(rng)}, 30.0 + 10.0 * unit(rng))
              .cast<float>());
    }
    ExpectTheLiteralDefinition(pts, camera, {{5, 3.0}, {2, 3.0}, {20, 3.0}, {40, 3.5}, {20, 2.5}},
                               "sparse seed " + std::to_string(seed));
  }
}

TEST(Projection, OcclusionBoundsHoldAtTheCornersOfTheWindows) {
  // v alone with one neighbour per quadrant at the window's far corner (half a pixel further out,
  // where the filter's range-based bounds on the dots are tightest), each at the range that gives
  // it a chosen dot; the four dots sum to just below or just above the threshold. The bounds'
  // slack shrinks with the radius (half a pixel of r + 1): at r = 40, one of 0.01 in a dot fails.
  const PinholeCamera camera(1000.0, 1000.0, 60.0, 60.0, 120, 120);  // narrow: rays ~ tangents
  const cv::Point v_px(60, 60);
  const Eigen::Vector3d v = camera.BackProject({v_px.x + 0.0, v_px.y + 0.0}, 20.0);
  auto neighbour = [&](int r, int sx, int sy, double dot) -> Eigen::Vector3f {
    const Eigen::Vector3d ray =
        camera.BackProject({v_px.x + sx * (r + 0.49), v_px.y + sy * (r + 0.49)}, 1.0).normalized();
    // The dot falls from 1 to 0 as the range grows from 0 to |v| / cos(angle between the rays).
    double lo = 0.0, hi = v.squaredNorm() / ray.dot(v);
    for (int i = 0; i < 100; ++i) {
      const double mid = 0.5 * (lo + hi);
      (((mid * ray - v).normalized().dot(-v.normalized()) > dot) ? lo : hi) = mid;
    }
    return (lo * ray).cast<float>();
  };
  constexpr double kMargin = 0.004;  // of the sum from the threshold
  for (const int r : {5, 20, 40}) {
    for (const double threshold : {3.0, 3.3}) {
      const double q = threshold / 4.0;
      std::vector<std::array<double, 4>> cases;
      for (const double side : {-1.0, 1.0}) {
        const double d = q + side * kMargin / 4;
        cases.push_back({d, d, d, d});
        for (const double a : {q + 0.006, q + 0.04, q + 0.1}) {
          for (int odd = 0; odd < 4; ++odd) {
            std::array<double, 4> dots = {a, a, a, a};
            dots[odd] = threshold - 3 * a + side * kMargin;
            cases.push_back(dots);
          }
        }
      }
      for (const auto& dots : cases) {
        std::vector<Eigen::Vector3f> pts = {v.cast<float>()};
        int k = 0;
        for (const auto& [sx, sy] : {std::pair{1, 1}, {1, -1}, {-1, 1}, {-1, -1}}) {
          pts.push_back(neighbour(r, sx, sy, dots[k++]));
        }
        ProjectionOptions o;
        o.occlusion_radius_px = r;
        o.occlusion_threshold = threshold;
        const DepthImage zbuffer = ProjectPoints(pts, camera, NoOcclusion());
        ASSERT_EQ(zbuffer.occupied.size(), 5u);
        std::set<int> ties;
        const bool expected = ReferenceHidden(zbuffer, pts, r, threshold, &ties)
                                  .count(v_px.y * camera.width + v_px.x) > 0;
        const bool by_design = dots[0] + dots[1] + dots[2] + dots[3] >= threshold;
        const bool hidden = ProjectPoints(pts, camera, o).index.at<int32_t>(v_px) < 0;
        std::ostringstream what;
        what << "r " << r << " threshold " << threshold << " dots " << dots[0] << " " << dots[1]
             << " " << dots[2] << " " << dots[3];
        EXPECT_EQ(expected, by_design) << what.str();
        EXPECT_EQ(hidden, expected) << what.str();
      }
    }
  }
}

TEST(Projection, EmptyInputAndNothingVisibleGiveAnEmptyValidImage) {
  for (const auto& pts :
       {std::vector<Eigen::Vector3f>{}, std::vector<Eigen::Vector3f>{{0, 0, -5}, {100, 0, 1}}}) {
    const DepthImage d = ProjectPoints(pts, kCamera, ProjectionOptions());
    EXPECT_EQ(d.depth_m.rows, 80);
    EXPECT_EQ(d.depth_m.cols, 100);
    EXPECT_TRUE(d.occupied.empty());
    EXPECT_EQ(cv::countNonZero(d.depth_m), 0);
    EXPECT_EQ(AlignmentScore(cv::Mat::zeros(80, 100, CV_8UC3), d), 0.0);
  }
}

TEST(Projection, ReusedProjectorClearsThePreviousPoints) {
  DepthProjector projector(kCamera, NoOcclusion());
  projector.Project({{1.0f, 0.5f, 10.0f}});
  const DepthImage& d = projector.Project({{0.0f, 0.0f, 3.0f}});
  EXPECT_FLOAT_EQ(d.depth_m.at<float>(45, 60), 0.0f);
  EXPECT_EQ(d.index.at<int32_t>(45, 60), -1);
  EXPECT_FLOAT_EQ(d.depth_m.at<float>(40, 50), 3.0f);
  EXPECT_EQ(d.occupied.size(), 1u);
}

TEST(Projection, KittiDepthPng) {
  test::TempDir dir;
  cv::Mat depth = cv::Mat::zeros(4, 5, CV_32F);
  depth.at<float>(1, 2) = 12.5f;
  depth.at<float>(3, 4) = 255.0f;
  WriteKittiDepthPng(dir / "d.png", depth);
  const cv::Mat read = cv::imread(dir / "d.png", cv::IMREAD_ANYDEPTH);
  ASSERT_EQ(read.type(), CV_16U);
  EXPECT_EQ(read.at<uint16_t>(1, 2), 3200);
  EXPECT_EQ(read.at<uint16_t>(3, 4), 65280);
  EXPECT_EQ(read.at<uint16_t>(0, 0), 0);
}

TEST(MapIndex, CropBoundariesInTheLidarFrame) {
  std::mt19937_64 rng(3);
  const Rigid3d map_from_velo = test::RandomRigid(rng, 50.0);
  const Rigid3d cam_from_velo = test::RandomRigid(rng, 1.0);
  const std::vector<Eigen::Vector3d> in_velo = {
      {99.0, 24.0, 0.0},  {-9.0, -24.0, 1.0}, {0.0, 0.0, 39.0},   // inside
      {101.0, 0.0, 0.0},  {-11.0, 0.0, 0.0},  {50.0, 26.0, 0.0},  // outside
      {50.0, -26.0, 0.0}, {50.0, 0.0, 41.0},  {50.0, 0.0, -21.0}};
  PointMap map;
  for (const auto& p : in_velo) {
    map.points.push_back((map_from_velo * p).cast<float>());
    map.intensity.push_back(0.5f);
  }
  const MapIndex index(map);
  std::vector<Eigen::Vector3f> in_cam;
  std::vector<uint32_t> ids;
  index.Crop(map_from_velo.Inverse(), cam_from_velo, CropOptions(), &in_cam, &ids);
  ASSERT_EQ(ids.size(), 3u);
  std::vector<uint32_t> sorted = ids;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(sorted, (std::vector<uint32_t>{0, 1, 2}));
  for (size_t k = 0; k < ids.size(); ++k) {
    EXPECT_LT((in_cam[k].cast<double>() - cam_from_velo * in_velo[ids[k]]).norm(), 1e-3);
  }
  PointMap empty;
  MapIndex(empty).Crop(Rigid3d(), Rigid3d(), CropOptions(), &in_cam, &ids);
  EXPECT_TRUE(in_cam.empty());
}

// Crop and the occlusion filter run in blocks on OpenMP's threads (core/parallel.h); their
// results are joined in block order, so one thread and several give the same points in the same
// order. A map of many cells, and a projection with many blocks of occupied pixels.
TEST(MapIndex, CropAndProjectionAreTheSameOnOneThreadAndOnSeveral) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<float> x(-10.0f, 100.0f), y(-25.0f, 25.0f), z(-2.0f, 5.0f);
  PointMap map;
  for (int k = 0; k < 60000; ++k) map.points.push_back({x(rng), y(rng), z(rng)});
  const MapIndex index(map);
  Eigen::Matrix3d velo_to_cam;  // camera x right = -velo y, y down = -velo z, z ahead = velo x
  velo_to_cam << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  const Rigid3d cam_from_velo(Eigen::Quaterniond(velo_to_cam), Eigen::Vector3d(0.0, -1.0, 0.0));
  const PinholeCamera camera(300.0, 300.0, 320.0, 100.0, 640, 200);
  const int threads_before = ParallelThreads();
  std::vector<Eigen::Vector3f> in_cam[2];
  std::vector<uint32_t> ids[2];
  DepthImage depth[2];
  for (const int run : {0, 1}) {
    SetParallelThreads(run == 0 ? 1 : 3);
    index.Crop(Rigid3d(), cam_from_velo, CropOptions(), &in_cam[run], &ids[run]);
    depth[run] = ProjectPoints(in_cam[run], camera, ProjectionOptions());
  }
  SetParallelThreads(threads_before);
  ASSERT_GT(ids[0].size(), 10000u);
  EXPECT_EQ(ids[0], ids[1]);
  ASSERT_EQ(in_cam[0].size(), in_cam[1].size());
  for (size_t k = 0; k < in_cam[0].size(); ++k) ASSERT_EQ(in_cam[0][k], in_cam[1][k]) << k;
  ASSERT_GT(depth[0].occupied.size(), 4000u);  // several blocks of the filter's 512 pixels
  EXPECT_LT(depth[0].occupied.size(),          // and the filter hides some
            ProjectPoints(in_cam[0], camera, NoOcclusion()).occupied.size());
  EXPECT_EQ(depth[0].occupied, depth[1].occupied);
  EXPECT_EQ(cv::norm(depth[0].depth_m, depth[1].depth_m, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(depth[0].index, depth[1].index, cv::NORM_INF), 0.0);
}

// The occupied pixels are listed row-major, and the image does not depend on the points' order
// (the localizer thins its correspondences in this list's order, and an LHMap file of version 3
// stores a map's points in another order than version 2): the same points shuffled give the same
// pixels, depths and points, with and without the occlusion filter.
TEST(Projection, OccupiedPixelsAreRowMajorWhateverThePointsOrder) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<float> x(-20.0f, 20.0f), y(-5.0f, 5.0f), z(2.0f, 60.0f);
  std::vector<Eigen::Vector3f> points;
  for (int k = 0; k < 20000; ++k) points.push_back({x(rng), y(rng), z(rng)});
  const std::vector<Eigen::Vector3f> shuffled =
      test::Permuted(points, test::ShuffledOrder(points.size(), 12));
  const PinholeCamera camera(300.0, 300.0, 320.0, 100.0, 640, 200);
  for (const bool filter : {false, true}) {
    ProjectionOptions o;
    o.occlusion_filter = filter;
    const DepthImage a = ProjectPoints(points, camera, o);
    const DepthImage b = ProjectPoints(shuffled, camera, o);
    ASSERT_GT(a.occupied.size(), 3000u) << filter;
    for (size_t k = 1; k < a.occupied.size(); ++k) {
      const cv::Point &before = a.occupied[k - 1], &at = a.occupied[k];
      ASSERT_TRUE(before.y < at.y || (before.y == at.y && before.x < at.x)) << k << " " << filter;
    }
    EXPECT_EQ(a.occupied, b.occupied) << filter;
    EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0) << filter;
    for (const cv::Point& p : a.occupied) {
      ASSERT_EQ(points[a.index.at<int32_t>(p)], shuffled[b.index.at<int32_t>(p)]) << p << filter;
    }
  }
}

// IntensityContrast: the largest intensity difference within the radius, as its literal
// definition over every pair gives it, on one thread and on several; the two sides of a
// reflectance edge and nothing away from it.
TEST(IntensityContrast, MatchesEveryPairAndMarksBothSidesOfAnEdge) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<float> coordinate(-3.0f, 3.0f), reflectance(0.0f, 1.0f);
  PointMap cloud;
  for (int k = 0; k < 3000; ++k) {
    cloud.points.push_back({coordinate(rng), coordinate(rng), coordinate(rng) * 0.1f});
    cloud.intensity.push_back(reflectance(rng));
  }
  constexpr double kRadius = 0.3;
  const int threads_before = ParallelThreads();
  SetParallelThreads(3);
  const std::vector<float> contrast = IntensityContrast(cloud, kRadius);
  SetParallelThreads(1);
  EXPECT_EQ(IntensityContrast(cloud, kRadius), contrast);
  SetParallelThreads(threads_before);
  ASSERT_EQ(contrast.size(), cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    float expected = 0.0f;
    for (size_t j = 0; j < cloud.size(); ++j) {
      if ((cloud.points[j] - cloud.points[i]).squaredNorm() <= kRadius * kRadius) {
        expected = std::max(expected, std::abs(cloud.intensity[j] - cloud.intensity[i]));
      }
    }
    ASSERT_EQ(contrast[i], expected) << i;
  }
  // A plane at 0.1 m spacing, dark for x < 1 m and bright beyond: only the points within the
  // nearest column on each side of x = 1 m sees the step.
  PointMap plane;
  for (int ix = 0; ix < 20; ++ix) {
    for (int iy = 0; iy < 20; ++iy) {
      plane.points.push_back({0.05f + 0.1f * ix, 0.05f + 0.1f * iy, 0.0f});
      plane.intensity.push_back(ix < 10 ? 0.2f : 0.8f);
    }
  }
  const std::vector<float> step = IntensityContrast(plane, 0.15);
  for (size_t i = 0; i < plane.size(); ++i) {
    const bool near_edge = std::abs(plane.points[i].x() - 1.0f) < 0.1f;
    EXPECT_NEAR(step[i], near_edge ? 0.6f : 0.0f, 1e-6) << plane.points[i].transpose();
  }
  plane.intensity.clear();  // no intensity: no contrast
  EXPECT_EQ(IntensityContrast(plane, 0.15), std::vector<float>(plane.size(), 0.0f));
  EXPECT_THROW(IntensityContrast(plane, 0.0), std::invalid_argument);
  EXPECT_THROW(IntensityContrast(plane, std::nan("")), std::invalid_argument);
}

TEST(Pcd, RoundTripAndBadFiles) {
  test::TempDir dir;
  PointMap map;
  map.points = {{1, 2, 3}, {-4.5f, 0.25f, 100}};
  map.intensity = {0.1f, 0.9f};
  WritePcd(dir / "m.pcd", map);
  const PointMap read = ReadPcd(dir / "m.pcd");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read.points[1], map.points[1]);
  EXPECT_FLOAT_EQ(read.intensity[1], 0.9f);
  WritePcd(dir / "empty.pcd", PointMap());
  EXPECT_EQ(ReadPcd(dir / "empty.pcd").size(), 0u);
  EXPECT_THROW(ReadPcd(dir / "missing.pcd"), FileError);
  test::WriteText(dir / "garbage.pcd", "this is not a point cloud\n");
  EXPECT_THROW(ReadPcd(dir / "garbage.pcd"), FileError);
  const std::string header =
      "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\n"
      "POINTS 2\nDATA ";
  test::WriteText(dir / "ascii.pcd", header + "ascii\n1 2 3\r\n4 5 6\n");
  const PointMap ascii = ReadPcd(dir / "ascii.pcd");
  ASSERT_EQ(ascii.size(), 2u);
  EXPECT_EQ(ascii.points[1], Eigen::Vector3f(4, 5, 6));
  test::WriteText(dir / "short.pcd", header + "ascii\n1 2 3\n");
  EXPECT_THROW(ReadPcd(dir / "short.pcd"), FileError);
  test::WriteText(dir / "truncated.pcd", header + "binary\n" + std::string(20, '\0'));
  try {
    ReadPcd(dir / "truncated.pcd");
    ADD_FAILURE() << "expected an error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
  test::WriteText(dir / "nan.pcd", header + "ascii\n1 nan 3\n4 5 6\n");
  EXPECT_THROW(ReadPcd(dir / "nan.pcd"), FileError);
}

// A map built from the tiny simulated sequence, shared by the tests below.
class TinyMapTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    test::SimulateTiny(dir_->path());
    seq_ = new KittiSequence(dir_->path(), "00");
    map_ = new PointMap(BuildMap(*seq_, MapBuildOptions(), false, &stats_));
  }
  static void TearDownTestSuite() {
    delete map_;
    delete seq_;
    delete dir_;
  }
  static test::TempDir* dir_;
  static KittiSequence* seq_;
  static PointMap* map_;
  static MapBuildStats stats_;
};
test::TempDir* TinyMapTest::dir_ = nullptr;
KittiSequence* TinyMapTest::seq_ = nullptr;
PointMap* TinyMapTest::map_ = nullptr;
MapBuildStats TinyMapTest::stats_;

TEST_F(TinyMapTest, ExpectedExtentAndDensity) {
  ASSERT_GT(map_->size(), 10000u);
  EXPECT_EQ(stats_.scans, 5u);
  EXPECT_LT(stats_.after_scan_voxel, stats_.raw_points);
  EXPECT_LE(stats_.final_points, stats_.after_map_voxel);
  // Every point lies within the LiDAR's range of some pose.
  for (size_t i = 0; i < map_->size(); i += 13) {
    double nearest = 1e9;
    for (size_t f = 0; f < seq_->size(); ++f) {
      nearest = std::min(
          nearest, (map_->points[i].cast<double>() - seq_->MapFromVelo(f).translation).norm());
    }
    ASSERT_LT(nearest, 120.0 + 0.5);
  }
  // At most one point per 0.1 m voxel.
  std::unordered_set<int64_t> voxels;
  for (const auto& p : map_->points) {
    const Eigen::Vector3i c = (p / 0.1f).array().floor().cast<int>();
    const int64_t key = (static_cast<int64_t>(c.x()) & 0x1FFFFF) |
                        ((static_cast<int64_t>(c.y()) & 0x1FFFFF) << 21) |
                        ((static_cast<int64_t>(c.z()) & 0x1FFFFF) << 42);
    EXPECT_TRUE(voxels.insert(key).second);
  }
  WritePcd(dir_->path() + "/map.pcd", *map_);
  EXPECT_EQ(ReadPcd(dir_->path() + "/map.pcd").size(), map_->size());
}

TEST_F(TinyMapTest, TheEgoBoxIsRemoved) {
  MapBuildOptions one_scan;
  one_scan.last_frame = 0;
  const PointMap map = BuildMap(*seq_, one_scan, false);
  ASSERT_GT(map.size(), 1000u);
  const Rigid3d velo_from_map = seq_->MapFromVelo(0).Inverse();
  for (const auto& p : map.points) {
    const Eigen::Vector3d v = velo_from_map * p.cast<double>();
    ASSERT_FALSE(std::abs(v.x()) < 3.0 - 0.1 && std::abs(v.y()) < 3.0 - 0.1) << v.transpose();
  }
}

TEST_F(TinyMapTest, ProjectionAtTheTruthLinesUpBetterThanPerturbedFrameAfterFrame) {
  const MapIndex index(*map_);
  const Rigid3d cam2_from_velo = seq_->calibration().Cam2FromVelo();
  std::mt19937_64 rng(11);
  auto score_at = [&](size_t f, const Rigid3d& cam_from_map) {
    std::vector<Eigen::Vector3f> local;
    index.Crop(cam2_from_velo.Inverse() * cam_from_map, cam2_from_velo, CropOptions(), &local,
               nullptr);
    return AlignmentScore(seq_->ReadImage(f), ProjectPoints(local, seq_->camera2(), {}));
  };
  for (size_t f = 0; f < seq_->size(); ++f) {
    const Rigid3d gt = seq_->Cam2FromMap(f);
    const double at_truth = score_at(f, gt);
    double off = 0.0;
    for (int k = 0; k < kPerturbations; ++k) {
      off += score_at(f, test::FixedSizePerturbation(rng, 0.3, 1.5) * gt) / kPerturbations;
    }
    EXPECT_GT(at_truth, kMinMapScoreRatio * off)
        << "frame " << f << ": " << at_truth << " vs " << off;
  }
}

}  // namespace
}  // namespace lhmap
