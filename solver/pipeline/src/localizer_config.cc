#include "lhmap/pipeline/localizer_config.h"

namespace lhmap::pipeline {

void LoadLocalizerSections(Config& config, LocalizerOptions* options) {
  config.Load("localizer", options);
  config.Load("crop", &options->crop);
  config.Load("projection", &options->projection);
  config.Load("refiner", &options->refiner);
  config.Load("edge_alignment", &options->edge_alignment);
  config.Load("forward_search", &options->forward_search);
  config.Load("ground", &options->ground);
}

void StoreLocalizerSections(const LocalizerOptions& options, Config* config) {
  config->Store("localizer", options);
  config->Store("crop", options.crop);
  config->Store("projection", options.projection);
  config->Store("refiner", options.refiner);
  config->Store("edge_alignment", options.edge_alignment);
  config->Store("forward_search", options.forward_search);
  config->Store("ground", options.ground);
}

}  // namespace lhmap::pipeline
