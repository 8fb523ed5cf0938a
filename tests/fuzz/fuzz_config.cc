// libFuzzer target: YAML configs, parsed and loaded into the options of every core, simulator, map,
// solver and localizer section (docs/development.md, "Sanitizers and fuzzing").
#include "fuzz_util.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"
#include "lhmap/mapping/map_build.h"
#include "lhmap/pipeline/localizer_config.h"
#include "lhmap/sim/sim_options.h"
#include "lhmap/solver/edge_align.h"
#include "lhmap/solver/posegraph_demo.h"
#include "lhmap/solver/refine.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return lhmap::fuzz::ReadAsFile(data, size, "config.yaml", [](const std::string& p) {
    lhmap::Config config = lhmap::Config::FromFile(p);
    lhmap::RefinerOptions refiner;
    lhmap::EdgeAlignOptions edge_alignment;
    lhmap::PoseGraphDemoOptions posegraph;
    lhmap::SimOptions sim;
    lhmap::MapBuildOptions map;
    lhmap::CropOptions crop;
    lhmap::ProjectionOptions projection;
    lhmap::pipeline::LocalizerOptions localizer;  // its crop, projection, refiner, edge_alignment
    lhmap::pipeline::EvalOptions eval;
    eval.map = "map.pcd";  // the one key without a default
    config.Load("refiner", &refiner);
    config.Load("edge_alignment", &edge_alignment);
    config.Load("posegraph", &posegraph);
    config.Load("sim", &sim);
    config.Load("map", &map);
    config.Load("crop", &crop);
    config.Load("projection", &projection);
    lhmap::pipeline::LoadLocalizerSections(config, &localizer);
    config.Load("eval", &eval);
    config.RejectUnusedSections();
    config.ToYaml();
  });
}
