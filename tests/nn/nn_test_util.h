// Shared by the torch tests.
#pragma once

#include "lhmap/nn/lhmap_net.h"
#include "lhmap/nn/pose_net.h"
#include "lhmap/nn/training_data.h"

namespace lhmap::test {

/// A small custom PoseNet for fast tests (64x192 input, the latent flow decoder).
inline nn::PoseNetOptions TinyPoseNetOptions() {
  nn::PoseNetOptions o = nn::PoseNetOptions::Preset("cpu");
  o.preset = "custom";
  o.input_height = 64;
  o.input_width = 192;
  o.encoder_channels = {4, 8, 8, 16, 16, 16};
  o.dense_channels = {16, 8};
  o.embedding_channels = 32;
  o.mlp_hidden = 32;
  o.flow_head_channels = 8;
  o.flow_decoder = "latent";
  o.match_refine_displacement = 0;
  o.match_coarse_displacement = 0;
  return o;
}

/// Samples of the tiny simulated sequence (test::SimulateTiny, images at 0.3 of its camera) at
/// TinyPoseNetOptions' input size, started up to max_t_m / max_r_deg off (0: at the truth).
inline nn::SampleOptions TinySampleOptions(double max_t_m, double max_r_deg) {
  nn::SampleOptions o;
  o.input_height = 64;
  o.input_width = 192;
  o.resize_scale = 0.3;
  o.max_t_m = max_t_m;
  o.max_r_deg = max_r_deg;
  return o;
}

/// A small LHMap generation network for fast tests.
inline nn::LHMapNetOptions TinyLHMapNetOptions() {
  nn::LHMapNetOptions o;
  o.heat_channels = {4, 8, 8, 16};
  o.heat_out_channels = 8;
  o.aux_channels = 8;
  return o;
}

}  // namespace lhmap::test
