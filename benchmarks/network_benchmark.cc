// Google Benchmark: PoseNet forward at batch 1 for both presets (and for the cpu preset with the
// image's pyramid reused, as in the localizer's later passes: the latent and the match flow
// decoders, the latter with and without its fine level, and the pose alone, as in a pass that
// takes the MLP pose), the fine matching volume with and without the fused inference kernels,
// and a training step at batch 8
// (cpu preset), with 2 LibTorch threads, after a warm-up (Google Benchmark's own).
#include <benchmark/benchmark.h>

#include "lhmap/nn/losses.h"
#include "lhmap/nn/pose_net.h"
#include "lhmap/nn/runtime.h"

namespace lhmap::nn {
namespace {

void SetThreads() {
  TorchRuntimeOptions runtime;
  runtime.num_threads = 2;
  ConfigureTorchRuntime(runtime);
}

void Forward(benchmark::State& state, const std::string& preset) {
  SetThreads();
  PoseNet net(PoseNetOptions::Preset(preset));
  net->eval();
  const auto& o = net->options();
  const torch::Tensor rgb = torch::randn({1, 3, o.input_height, o.input_width});
  const torch::Tensor depth = torch::rand({1, 1, o.input_height, o.input_width});
  torch::NoGradGuard no_grad;
  for (int i = 0; i < 3; ++i) net->forward(rgb, depth);  // warm-up
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(rgb, depth).translation.data_ptr());
}

void BM_ForwardCpuPreset(benchmark::State& state) { Forward(state, "cpu"); }
BENCHMARK(BM_ForwardCpuPreset)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the localizer's second and third passes cost: the image's pyramid is reused.
void ForwardEncoded(benchmark::State& state, const std::string& flow_decoder, int refine,
                    bool with_flow) {
  SetThreads();
  PoseNetOptions options = PoseNetOptions::Preset("cpu");
  options.flow_decoder = flow_decoder;
  options.match_refine_displacement = refine;
  PoseNet net(options);
  net->eval();
  const auto& o = net->options();
  const torch::Tensor rgb = torch::randn({1, 3, o.input_height, o.input_width});
  const torch::Tensor depth = torch::rand({1, 1, o.input_height, o.input_width});
  torch::NoGradGuard no_grad;
  const std::vector<torch::Tensor> features = net->EncodeImage(rgb);
  for (int i = 0; i < 3; ++i) net->ForwardEncoded(features, depth, {with_flow});  // warm-up
  for (auto _ : state) {
    benchmark::DoNotOptimize(
        net->ForwardEncoded(features, depth, {with_flow}).translation.data_ptr());
  }
}
void BM_ForwardEncodedCpuPreset(benchmark::State& state) {
  ForwardEncoded(state, "latent", 0, true);
}
BENCHMARK(BM_ForwardEncodedCpuPreset)->Unit(benchmark::kMillisecond)->UseRealTime();
void BM_ForwardEncodedCpuPresetMatch(benchmark::State& state) {
  ForwardEncoded(state, "match", 0, true);
}
BENCHMARK(BM_ForwardEncodedCpuPresetMatch)->Unit(benchmark::kMillisecond)->UseRealTime();
// The shipped model's: the match decoder with its fine level (reach 3).
void BM_ForwardEncodedCpuPresetMatchFine(benchmark::State& state) {
  ForwardEncoded(state, "match", 3, true);
}
BENCHMARK(BM_ForwardEncodedCpuPresetMatchFine)->Unit(benchmark::kMillisecond)->UseRealTime();
void BM_ForwardEncodedCpuPresetPoseOnly(benchmark::State& state) {
  ForwardEncoded(state, "match", 3, false);
}
BENCHMARK(BM_ForwardEncodedCpuPresetPoseOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

// The matching volumes' inference kernels against the LibTorch expressions training
// differentiates (inputs that require a gradient take that path): the fine level's volume (16
// channels, 48 x 160 cells, reach 3) and its soft-argmax, at batch 1.
void MatchVolume(benchmark::State& state, bool fused) {
  SetThreads();
  const torch::Tensor f1 = torch::randn({1, 16, 48, 160}).requires_grad_(!fused);
  const torch::Tensor f2 = torch::randn({1, 16, 48, 160}).requires_grad_(!fused);
  for (auto _ : state) {
    const torch::Tensor logits = MatchLogits(f1, f2, 3);
    benchmark::DoNotOptimize(SoftArgmaxFlow(logits, 3).first.data_ptr());
  }
}
void BM_FineMatchVolumeFused(benchmark::State& state) { MatchVolume(state, true); }
BENCHMARK(BM_FineMatchVolumeFused)->Unit(benchmark::kMillisecond)->UseRealTime();
void BM_FineMatchVolumeAutograd(benchmark::State& state) { MatchVolume(state, false); }
BENCHMARK(BM_FineMatchVolumeAutograd)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_ForwardPaperPreset(benchmark::State& state) { Forward(state, "paper"); }
BENCHMARK(BM_ForwardPaperPreset)->Unit(benchmark::kMillisecond)->UseRealTime()->MinTime(2.0);

void BM_TrainStepCpuPresetBatch8(benchmark::State& state) {
  SetThreads();
  PoseNet net(PoseNetOptions::Preset("cpu"));
  const auto& o = net->options();
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-4));
  const torch::Tensor rgb = torch::randn({8, 3, o.input_height, o.input_width});
  const torch::Tensor depth = torch::rand({8, 1, o.input_height, o.input_width});
  const torch::Tensor q_gt = torch::tensor({{1.0f, 0.0f, 0.0f, 0.0f}}).repeat({8, 1});
  const torch::Tensor t_gt = torch::zeros({8, 3});
  for (auto _ : state) {
    adam.zero_grad();
    const PoseNetOutput out = net->forward(rgb, depth);
    torch::Tensor loss =
        LearnedWeightLoss(TranslationLoss(out.translation, t_gt),
                          QuaternionAngleLoss(out.rotation_wxyz, q_gt), out.w_x, out.w_q);
    loss.backward();
    adam.step();
  }
}
BENCHMARK(BM_TrainStepCpuPresetBatch8)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace lhmap::nn

// Google Benchmark's main, with the library that serves LibTorch's sgemm_ in the context lines.
int main(int argc, char** argv) {
  benchmark::AddCustomContext("blas", lhmap::nn::BlasLibrary());
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
