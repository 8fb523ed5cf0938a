// Google Benchmark: the parts of edge alignment (solver/edge_align.h) at KITTI's image size on the
// synthetic scene of solver/synthetic.h (about 74k map points): the image's edge distance field,
// the edge-point selection, and the whole alignment from 0.15 m / 0.4 deg off (the field, one
// selection and one solve with the defaults).
#include <benchmark/benchmark.h>

#include "lhmap/solver/edge_align.h"
#include "lhmap/solver/synthetic.h"

namespace lhmap {
namespace {

struct Fixture {
  SyntheticEdgeScene scene;
  Rigid3d start;
  Fixture() {
    scene =
        MakeSyntheticEdgeScene(PinholeCamera(718.856, 718.856, 607.1928, 185.2157, 1241, 376), 1);
    std::mt19937_64 rng(2);
    start = PerturbPose(rng, scene.gt_cam_from_map, 0.15, 0.4);
  }
};

const Fixture& GetFixture() {
  static const Fixture fixture;
  return fixture;
}

void BM_EdgeDistanceField(benchmark::State& state) {
  const Fixture& f = GetFixture();
  const EdgeAlignOptions options;
  for (auto _ : state) benchmark::DoNotOptimize(EdgeDistanceField(options, f.scene.grey));
}
BENCHMARK(BM_EdgeDistanceField)->Unit(benchmark::kMillisecond);

void BM_SelectEdgePoints(benchmark::State& state) {
  const Fixture& f = GetFixture();
  const EdgeAlignOptions options;
  size_t selected = 0;
  for (auto _ : state) {
    selected = SelectEdgePoints(options, f.scene.camera, f.scene.points, f.scene.intensity, f.start)
                   .size();
  }
  state.counters["points"] = static_cast<double>(f.scene.points.size());
  state.counters["selected"] = static_cast<double>(selected);
}
BENCHMARK(BM_SelectEdgePoints)->Unit(benchmark::kMillisecond);

void BM_AlignToImageEdges(benchmark::State& state) {
  const Fixture& f = GetFixture();
  const EdgeAlignOptions options;
  for (auto _ : state) {
    Rigid3d x = f.start;
    benchmark::DoNotOptimize(AlignToImageEdges(options, f.scene.camera, f.scene.grey,
                                               f.scene.points, f.scene.intensity, &x));
  }
}
BENCHMARK(BM_AlignToImageEdges)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lhmap

BENCHMARK_MAIN();
