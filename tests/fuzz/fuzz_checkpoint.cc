// libFuzzer target: the checkpoint reader (header: format, preset, architecture, step; then the
// parameters) of a tiny PoseNet (docs/development.md, "Sanitizers and fuzzing"). LibTorch itself is
// not instrumented; what is checked is that lhmap turns every bad archive into a FileError.
#include "fuzz_util.h"
#include "lhmap/nn/pose_net.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static lhmap::nn::PoseNetOptions options = [] {
    lhmap::nn::PoseNetOptions o = lhmap::nn::PoseNetOptions::Preset("cpu");
    // The seed corpus' tiny network (tests/fuzz/corpus/checkpoint/tiny.ckpt).
    o.input_height = 64;
    o.input_width = 64;
    o.encoder_channels = {2, 2, 2, 2, 2, 2};
    o.stem_channels = 2;
    o.dense_channels = {2};
    o.embedding_channels = 4;
    o.mlp_hidden = 4;
    o.flow_head_channels = 2;
    o.max_displacement = 1;
    o.flow_decoder = "latent";
    return o;
  }();
  static lhmap::nn::PoseNet net(options);
  return lhmap::fuzz::ReadAsFile(data, size, "checkpoint.ckpt",
                                 [](const std::string& p) { lhmap::nn::LoadCheckpoint(p, net); });
}
