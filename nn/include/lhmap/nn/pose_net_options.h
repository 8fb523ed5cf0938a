// PoseNet's architecture options, without LibTorch (what configs, apps and the localizer need).
#pragma once

#include <string>
#include <vector>

#include "lhmap/core/config.h"

namespace lhmap::nn {

/// Architecture preset (YAML section `network`). `paper` is the authors' 384x1280 network; `cpu`
/// is a smaller input and widths for this project's 2-core machines (docs/network.md).
struct PoseNetOptions {
  std::string preset = "cpu";
  int input_height = 192;  // multiples of 64 (six stride-2 levels)
  int input_width = 640;
  std::vector<int> encoder_channels = {8, 16, 32, 48, 64, 96};  // levels 1/2 .. 1/64
  int stem_channels = 4;                                        // RGB full-resolution stem
  std::vector<int> dense_channels = {64, 64, 48, 32, 16};       // PWC dense block
  int embedding_channels = 128;                                 // E (and the heat H) at 1/16
  int mlp_hidden = 128;
  int max_displacement = 4;     // correlation md: 81 channels
  int flow_head_channels = 32;  // the per-pixel flow head
  double flow_scale = 20.0;     // the flow head predicts flow / flow_scale (PWC-Net's 1/20), so
                                // that its small initial outputs need not grow to tens of pixels
  // How the flow is decoded (docs/network.md; the `cpu` preset uses `match`, `paper` `latent`):
  // `latent` (the 1/64 flow is a free latent and the per-pixel flow comes from E alone),
  // `coarse_to_fine` (PWC-Net's: the 1/64 and 1/32 flows are outputs, supervised in training, the
  // image features are warped by them, and the per-pixel flow refines the 1/32 flow) or `match`
  // (the per-pixel flow and its confidence are read off a matching volume of learned 1/8
  // descriptors, trained with a matching loss; the pose path is `latent`'s).
  std::string flow_decoder = "latent";
  int match_displacement = 6;  // `match`: the volume's reach in 1/8 cells, (2 r + 1)^2 candidates
  int match_channels = 32;     // `match`: descriptor channels
  // `match`: the reach in 1/4 cells of a second, finer matching level that refines the 1/8 flow
  // (its image descriptors warped by that flow, PWC-Net style; 0: no fine level), and its
  // descriptor channels.
  int match_refine_displacement = 0;
  int match_refine_channels = 16;
  // `match`: the reach in 1/16 cells of a coarser matching level (0: none), and its descriptor
  // channels. Its flow is where the 1/8 level starts matching in the calls that ask for it
  // (FlowRequest::from_coarse: the localizer's first passes, whose displacements exceed the 1/8
  // level's reach).
  int match_coarse_displacement = 0;
  int match_coarse_channels = 32;

  /// The named preset's values (throws std::invalid_argument for an unknown name).
  static PoseNetOptions Preset(const std::string& name);
  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("preset", preset);
    v("input_height", input_height);
    v("input_width", input_width);
    v("encoder_channels", encoder_channels);
    v("stem_channels", stem_channels);
    v("dense_channels", dense_channels);
    v("embedding_channels", embedding_channels);
    v("mlp_hidden", mlp_hidden);
    v("max_displacement", max_displacement);
    v("flow_head_channels", flow_head_channels);
    v("flow_scale", flow_scale);
    v("flow_decoder", flow_decoder);
    v("match_displacement", match_displacement);
    v("match_channels", match_channels);
    v("match_refine_displacement", match_refine_displacement);
    v("match_refine_channels", match_refine_channels);
    v("match_coarse_displacement", match_coarse_displacement);
    v("match_coarse_channels", match_coarse_channels);
  }
  void Check() const;
  /// A text that identifies the architecture; checkpoints store it and loading compares it.
  std::string Fingerprint() const;
};

/// YAML section `network`: the preset named by `network.preset` (default cpu), then the section's
/// keys over its defaults.
PoseNetOptions LoadPoseNetOptions(Config& config);

}  // namespace lhmap::nn
