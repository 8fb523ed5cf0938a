// Google Benchmark: crop + project + z-buffer + occlusion filter at 1241x376, for a 5000-point
// LHMap and for a full local map, on one core. The map is built from a simulated sequence
// (configs/sim/demo.yaml's world, 40 frames) when the benchmark starts.
#include <benchmark/benchmark.h>

#include <random>

#include "lhmap/core/config.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"
#include "lhmap/sim/simulator.h"

namespace lhmap {
namespace {

struct Fixture {
  KittiCalibration calibration;
  PinholeCamera camera;
  Rigid3d cam_from_map;
  PointMap map, lhmap;
  std::unique_ptr<MapIndex> map_index, lhmap_index;

  Fixture() {
    SimOptions sim;
    sim.frames = {40};
    sim.seeds = {100};
    sim.render.threads = 1;
    const SequenceSimulator simulator(sim, 0);
    calibration = simulator.calibration();
    camera = simulator.camera2();
    // The map: every scan in the map frame on a 0.1 m voxel hash (what build-map keeps).
    std::unordered_map<int64_t, Eigen::Vector3f> voxels;
    for (size_t f = 0; f < simulator.num_frames(); f += 2) {
      const Rigid3d map_from_velo = simulator.map_from_cam0()[f] * calibration.cam0_from_velo;
      for (const auto& p : simulator.Scan(f).points) {
        const Eigen::Vector3f q = (map_from_velo * p.cast<double>()).cast<float>();
        const Eigen::Vector3i c = (q / 0.1f).array().floor().cast<int>();
        voxels.emplace((static_cast<int64_t>(c.x()) & 0x1FFFFF) |
                           ((static_cast<int64_t>(c.y()) & 0x1FFFFF) << 21) |
                           ((static_cast<int64_t>(c.z()) & 0x1FFFFF) << 42),
                       q);
      }
    }
    for (const auto& [key, p] : voxels) {
      map.points.push_back(p);
      map.intensity.push_back(0.0f);
    }
    cam_from_map = calibration.Cam2FromCam0() * simulator.map_from_cam0()[20].Inverse();
    map_index = std::make_unique<MapIndex>(map);
    // A 5000-point LHMap: points the camera sees at this pose.
    std::vector<Eigen::Vector3f> local;
    std::vector<uint32_t> ids;
    map_index->Crop(VeloFromMap(), calibration.Cam2FromVelo(), CropOptions(), &local, &ids);
    const DepthImage depth = ProjectPoints(local, camera, ProjectionOptions());
    std::mt19937_64 rng(1);
    std::vector<cv::Point> visible = depth.occupied;
    std::shuffle(visible.begin(), visible.end(), rng);
    for (size_t k = 0; k < std::min<size_t>(5000, visible.size()); ++k) {
      lhmap.points.push_back(map.points[ids[depth.index.at<int32_t>(visible[k])]]);
      lhmap.intensity.push_back(0.0f);
    }
    lhmap_index = std::make_unique<MapIndex>(lhmap);
  }
  Rigid3d VeloFromMap() const { return calibration.Cam2FromVelo().Inverse() * cam_from_map; }
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

void CropAndProject(benchmark::State& state, const MapIndex& index, bool occlusion = true) {
  const Fixture& f = GetFixture();
  ProjectionOptions options;
  options.occlusion_filter = occlusion;
  DepthProjector projector(f.camera, options);
  std::vector<Eigen::Vector3f> local;
  size_t cropped = 0, kept = 0;
  for (auto _ : state) {
    index.Crop(f.VeloFromMap(), f.calibration.Cam2FromVelo(), CropOptions(), &local, nullptr);
    const DepthImage& depth = projector.Project(local);
    cropped = local.size();
    kept = depth.occupied.size();
    benchmark::DoNotOptimize(depth.depth_m.data);
  }
  state.counters["map_points"] = static_cast<double>(index.size());
  state.counters["cropped"] = static_cast<double>(cropped);
  state.counters["projected"] = static_cast<double>(kept);
}

void BM_CropProjectLHMap5000(benchmark::State& state) {
  CropAndProject(state, *GetFixture().lhmap_index);
}
BENCHMARK(BM_CropProjectLHMap5000)->Unit(benchmark::kMillisecond);

void BM_CropProjectLHMap5000ZBufferOnly(benchmark::State& state) {
  CropAndProject(state, *GetFixture().lhmap_index, false);
}
BENCHMARK(BM_CropProjectLHMap5000ZBufferOnly)->Unit(benchmark::kMillisecond);

void BM_CropProjectFullLocalMap(benchmark::State& state) {
  CropAndProject(state, *GetFixture().map_index);
}
BENCHMARK(BM_CropProjectFullLocalMap)->Unit(benchmark::kMillisecond);

// The same without the occlusion filter (z-buffer only, as LHMap-loc's evaluation does).
void BM_CropProjectFullLocalMapZBufferOnly(benchmark::State& state) {
  CropAndProject(state, *GetFixture().map_index, false);
}
BENCHMARK(BM_CropProjectFullLocalMapZBufferOnly)->Unit(benchmark::kMillisecond);

void BM_CropOnlyFullLocalMap(benchmark::State& state) {
  const Fixture& f = GetFixture();
  std::vector<Eigen::Vector3f> local;
  for (auto _ : state) {
    f.map_index->Crop(f.VeloFromMap(), f.calibration.Cam2FromVelo(), CropOptions(), &local,
                      nullptr);
    benchmark::DoNotOptimize(local.data());
  }
}
BENCHMARK(BM_CropOnlyFullLocalMap)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lhmap

BENCHMARK_MAIN();
