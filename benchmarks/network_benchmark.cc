// Google Benchmark: PoseNet forward at batch 1 for both presets (and for the cpu preset with the
// image's pyramid reused, as in the localizer's later passes: the latent and the match flow
// decoders, the latter with and without its fine level, and the pose alone, as in a pass that
// takes the MLP pose), the fine matching volume with and without the fused inference kernels,
// and a training step at batch 8
// (cpu preset), with 2 LibTorch threads, after a warm-up (Google Benchmark's own).
//
// Each forward also reports the network's work and rate: GFLOP (per call, as LibTorch's profiler
// counts them) and GFLOP/s, and that rate as a share of this machine's own rates measured in the
// same run before the benchmarks (the context lines `gemm_gflops` and `conv3x3_gflops`): `of_gemm`
// and `of_conv3x3` (docs/development.md, "Where a frame's time goes").
#include <benchmark/benchmark.h>
#include <torch/csrc/autograd/profiler_legacy.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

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

// 2 x the multiply-adds of a transposed convolution (which LibTorch 1.13's profiler does not
// count) from its recorded input shapes: every input value meets Cout / groups x kH x kW weights.
uint64_t TransposedConvFlops(const std::vector<std::vector<int64_t>>& shapes) {
  if (shapes.size() < 2 || shapes[0].size() != 4 || shapes[1].size() != 4) return 0;
  uint64_t inputs = 1, per_input = 1;
  for (int64_t d : shapes[0]) inputs *= static_cast<uint64_t>(d);
  for (size_t k = 1; k < 4; ++k) per_input *= static_cast<uint64_t>(shapes[1][k]);
  return 2 * inputs * per_input;
}

// The GFLOP of one call of `f` as LibTorch's profiler counts them (convolutions, matrix products,
// elementwise products and sums; 2 per multiply-add), with the transposed convolutions added, and
// PoseNet's convolutions sent through LibTorch's dispatch for the count (DispatchedConvolutions).
// Work outside ATen operators (the fused matching kernels of nn/src/inference_kernels.cc) is not
// counted, so the rates are lower bounds.
double CountGflop(const std::function<void()>& f) {
  namespace prof = torch::autograd::profiler;
  // PoseNet's convolutions through aten::conv2d, which the profiler counts (the same work).
  const DispatchedConvolutions dispatched;
  using torch::profiler::impl::ProfilerConfig;
  using torch::profiler::impl::ProfilerState;
  prof::enableProfilerLegacy(ProfilerConfig(ProfilerState::CPU, /*report_input_shapes=*/true,
                                            /*profile_memory=*/false, /*with_stack=*/false,
                                            /*with_flops=*/true));
  f();
  prof::thread_event_lists lists = prof::disableProfilerLegacy();
  uint64_t flops = 0;
  for (auto& list : lists) {
    for (auto& event : list) {
      flops += event.flops();
      if (event.kind() == prof::EventKind::PushRange &&
          std::string(event.name()) == "aten::conv_transpose2d") {
        flops += TransposedConvFlops(event.shapes());
      }
    }
  }
  return static_cast<double>(flops) * 1e-9;
}

// The median GFLOP/s of `f`, which does `gflop` of work, over `runs` timed calls after 3 warm-up
// calls.
double MedianRate(const std::function<void()>& f, double gflop, int runs) {
  for (int i = 0; i < 3; ++i) f();
  std::vector<double> rates;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    rates.push_back(gflop / s);
  }
  std::nth_element(rates.begin(), rates.begin() + runs / 2, rates.end());
  return rates[runs / 2];
}

// This machine's rates with the benchmarks' threads, measured once in main: a 1024^3 float GEMM,
// and a 3x3 convolution of the size of the cpu preset's middle layers (64 -> 64 channels at 48 x
// 160, batch 1, padding 1).
struct MachineRates {
  double gemm_gflops = 0.0;
  double conv3x3_gflops = 0.0;
  double conv3x3_gflop = 0.0;           // its work, 2 x its multiply-adds
  double conv3x3_profiler_gflop = 0.0;  // the same as CountGflop counts it (a check of the count)
  // A 4x4 stride-2 transposed convolution (32 -> 16 channels from 48 x 160): its work and the
  // count of it, as a check of TransposedConvFlops.
  double deconv_gflop = 0.0, deconv_profiler_gflop = 0.0;
};
MachineRates g_rates;

MachineRates MeasureMachineRates() {
  SetThreads();
  torch::NoGradGuard no_grad;
  MachineRates r;
  const torch::Tensor a = torch::randn({1024, 1024}), b = torch::randn({1024, 1024});
  r.gemm_gflops = MedianRate([&] { benchmark::DoNotOptimize(torch::mm(a, b).data_ptr()); },
                             2.0 * 1024 * 1024 * 1024 * 1e-9, 21);
  const torch::Tensor x = torch::randn({1, 64, 48, 160}), w = torch::randn({64, 64, 3, 3});
  const auto conv = [&] {
    benchmark::DoNotOptimize(torch::conv2d(x, w, {}, {1, 1}, {1, 1}, {1, 1}).data_ptr());
  };
  r.conv3x3_gflop = 2.0 * 64 * 64 * 9 * 48 * 160 * 1e-9;
  r.conv3x3_gflops = MedianRate(conv, r.conv3x3_gflop, 21);
  r.conv3x3_profiler_gflop = CountGflop(conv);
  const torch::Tensor y = torch::randn({1, 32, 48, 160}), v = torch::randn({32, 16, 4, 4});
  r.deconv_gflop = 2.0 * 32 * 48 * 160 * 16 * 4 * 4 * 1e-9;
  r.deconv_profiler_gflop = CountGflop([&] {
    benchmark::DoNotOptimize(torch::conv_transpose2d(y, v, {}, {2, 2}, {1, 1}).data_ptr());
  });
  return r;
}

// Times the benchmark loop over `f` and reports the work and rates described at the top.
void RunAndReportRate(benchmark::State& state, const std::function<void()>& f) {
  const double gflop = CountGflop(f);
  const auto t0 = std::chrono::steady_clock::now();
  for (auto _ : state) f();
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate =
      state.iterations() > 0 ? gflop * static_cast<double>(state.iterations()) / s : 0.0;
  state.counters["GFLOP"] = gflop;
  state.counters["GFLOP/s"] = rate;
  if (g_rates.gemm_gflops > 0.0) state.counters["of_gemm"] = rate / g_rates.gemm_gflops;
  if (g_rates.conv3x3_gflops > 0.0) state.counters["of_conv3x3"] = rate / g_rates.conv3x3_gflops;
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
  RunAndReportRate(
      state, [&] { benchmark::DoNotOptimize(net->forward(rgb, depth).translation.data_ptr()); });
}

void BM_ForwardCpuPreset(benchmark::State& state) { Forward(state, "cpu"); }
BENCHMARK(BM_ForwardCpuPreset)->Unit(benchmark::kMillisecond)->UseRealTime();

// What the localizer's second and third passes cost: the image's pyramid and matching descriptors
// are reused.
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
  std::vector<torch::Tensor> features = net->EncodeImage(rgb);
  // As the localizer asks in passes 2 and 3: the image's matching descriptors computed once per
  // frame with its pyramid, no coarse (1/16) level, and the match decoder's flow and heat on its
  // grid (its network resizes them with OpenCV, about 0.2 ms not timed here).
  if (with_flow) net->AppendImageDescriptors(&features);
  FlowRequest request;
  request.flow = with_flow;
  request.input_size = flow_decoder != "match";
  request.coarse_logits = false;
  for (int i = 0; i < 3; ++i) net->ForwardEncoded(features, depth, request);  // warm-up
  RunAndReportRate(state, [&] {
    benchmark::DoNotOptimize(net->ForwardEncoded(features, depth, request).translation.data_ptr());
  });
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

// Google Benchmark's main, with the library that serves LibTorch's sgemm_ and this machine's
// GEMM and convolution rates in the context lines.
int main(int argc, char** argv) {
  benchmark::AddCustomContext("blas", lhmap::nn::BlasLibrary());
  lhmap::nn::g_rates = lhmap::nn::MeasureMachineRates();
  const lhmap::nn::MachineRates& r = lhmap::nn::g_rates;
  benchmark::AddCustomContext(
      "gemm_gflops", std::to_string(r.gemm_gflops) + " (1024^3 float, 2 threads, median of 21)");
  benchmark::AddCustomContext("conv3x3_gflops",
                              std::to_string(r.conv3x3_gflops) +
                                  " (64 -> 64 channels at 48 x 160, 2 threads, median of 21; "
                                  "its GFLOP as the profiler counts the networks': " +
                                  std::to_string(r.conv3x3_profiler_gflop) + " of " +
                                  std::to_string(r.conv3x3_gflop) + ")");
  benchmark::AddCustomContext("flop_count_check",
                              "a 4x4 stride-2 transposed convolution, 32 -> 16 channels from 48 x "
                              "160: counted " +
                                  std::to_string(r.deconv_profiler_gflop) + " GFLOP of " +
                                  std::to_string(r.deconv_gflop));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
