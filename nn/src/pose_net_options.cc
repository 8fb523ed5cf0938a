#include "lhmap/nn/pose_net_options.h"

#include <sstream>
#include <stdexcept>

#include "lhmap/core/config.h"

namespace lhmap::nn {

PoseNetOptions PoseNetOptions::Preset(const std::string& name) {
  PoseNetOptions o;
  o.preset = name;
  if (name == "cpu") {
    o.flow_decoder = "match";  // the shipped model's (docs/training.md)
    o.match_refine_displacement = 3;
    o.match_coarse_displacement = 6;
    return o;
  }
  if (name == "paper") {
    o.input_height = 384;
    o.input_width = 1280;
    o.encoder_channels = {16, 32, 64, 96, 128, 196};
    o.stem_channels = 8;
    o.dense_channels = {128, 128, 96, 64, 32};
    o.embedding_channels = 512;
    o.mlp_hidden = 512;
    o.flow_head_channels = 64;
    return o;
  }
  throw std::invalid_argument("network.preset must be one of {paper, cpu}, got '" + name + "'");
}

void PoseNetOptions::Check() const {
  CheckOneOf("preset", preset, {"paper", "cpu", "custom"});
  CheckInRange("input_height", input_height, 64, 4096);
  CheckInRange("input_width", input_width, 64, 8192);
  if (input_height % 64 != 0 || input_width % 64 != 0) {
    throw std::invalid_argument("input_height and input_width must be multiples of 64, got " +
                                std::to_string(input_height) + "x" + std::to_string(input_width));
  }
  if (encoder_channels.size() != 6) {
    throw std::invalid_argument("encoder_channels must have 6 values (levels 1/2 .. 1/64)");
  }
  if (dense_channels.empty()) throw std::invalid_argument("dense_channels must not be empty");
  for (int c : encoder_channels) CheckInRange("encoder_channels", c, 1, 4096);
  for (int c : dense_channels) CheckInRange("dense_channels", c, 1, 4096);
  CheckInRange("stem_channels", stem_channels, 1, 1024);
  CheckInRange("embedding_channels", embedding_channels, 2, 8192);
  CheckInRange("mlp_hidden", mlp_hidden, 2, 8192);
  CheckInRange("max_displacement", max_displacement, 1, 16);
  CheckInRange("flow_head_channels", flow_head_channels, 1, 1024);
  CheckInRange("flow_scale", flow_scale, 1e-3, 1e3);
  CheckOneOf("flow_decoder", flow_decoder, {"latent", "coarse_to_fine", "match"});
  CheckInRange("match_displacement", match_displacement, 1, 16);
  CheckInRange("match_channels", match_channels, 1, 1024);
  CheckInRange("match_refine_displacement", match_refine_displacement, 0, 16);
  CheckInRange("match_refine_channels", match_refine_channels, 1, 1024);
  CheckInRange("match_coarse_displacement", match_coarse_displacement, 0, 16);
  CheckInRange("match_coarse_channels", match_coarse_channels, 1, 1024);
}

std::string PoseNetOptions::Fingerprint() const {
  std::ostringstream os;
  os << "in " << input_height << "x" << input_width << " enc";
  for (int c : encoder_channels) os << " " << c;
  os << " stem " << stem_channels << " dense";
  for (int c : dense_channels) os << " " << c;
  os << " E " << embedding_channels << " mlp " << mlp_hidden << " md " << max_displacement
     << " flowhead " << flow_head_channels << " flowscale " << flow_scale;
  // Absent for `latent`, so that checkpoints written before the option keep their fingerprint.
  if (flow_decoder == "coarse_to_fine") os << " decoder c2f";
  if (flow_decoder == "match") {
    os << " decoder match r " << match_displacement << " mc " << match_channels;
    if (match_refine_displacement > 0) {
      os << " refine r " << match_refine_displacement << " mc " << match_refine_channels;
    }
    if (match_coarse_displacement > 0) {
      os << " coarse r " << match_coarse_displacement << " mc " << match_coarse_channels;
    }
  }
  return os.str();
}

PoseNetOptions LoadPoseNetOptions(Config& config) {
  // The preset chooses the defaults of every other network key.
  PoseNetOptions network =
      PoseNetOptions::Preset(config.Peek<std::string>("network", "preset", "cpu"));
  config.Load("network", &network);
  return network;
}

}  // namespace lhmap::nn
