// The localizer's YAML sections in one place (docs/config.md): `localizer`, `crop`, `projection`,
// `refiner`, `edge_alignment`, `forward_search` and `ground` into LocalizerOptions, and `eval`. The
// network's own sections (`network`, `torch`) belong to the network's library
// (lhmap/nn/pose_net_options.h, LoadPoseNetOptions).
#pragma once

#include "lhmap/core/config.h"
#include "lhmap/pipeline/evaluate.h"
#include "lhmap/pipeline/localizer.h"

namespace lhmap::pipeline {

/// Fills `options` from the seven sections (absent keys keep their values); errors name the file,
/// line and key.
void LoadLocalizerSections(Config& config, LocalizerOptions* options);
/// Writes the seven sections (the effective config a run saves).
void StoreLocalizerSections(const LocalizerOptions& options, Config* config);

}  // namespace lhmap::pipeline
