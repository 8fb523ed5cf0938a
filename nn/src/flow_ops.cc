#include <cmath>
#include <stdexcept>
#include <vector>

#include "inference_kernels.h"
#include "lhmap/nn/pose_net.h"

namespace lhmap::nn {
namespace F = torch::nn::functional;
namespace {

torch::Tensor LRelu(const torch::Tensor& x) { return torch::leaky_relu(x, 0.1); }

}  // namespace

torch::Tensor CostVolume(const torch::Tensor& f1, const torch::Tensor& f2, int md) {
  const int64_t b = f1.size(0), c = f1.size(1), h = f1.size(2), w = f1.size(3);
  const int64_t k = 2 * md + 1;
  // Inference: one fused loop (benchmarks/network_benchmark).
  if (UseInferenceKernel({&f1, &f2})) return VolumeKernel(f1, f2, md, false);
  // Training (differentiable). Small volumes (the pyramid's coarse levels) in one batched
  // product: LibTorch's per-op cost dominates a loop of (2 md + 1)^2 small products there. Larger
  // ones (the match decoder's) shift by shift, which was also faster there before the fused loop
  // (benchmarks/network_benchmark: 34 ms against 194 ms unfolded for a pass of the cpu preset's
  // match decoder), and keeps the memory of the unfolded [B, C, k^2, H, W] tensor bounded. All
  // three give the same numbers up to float summation order.
  constexpr int64_t kMaxUnfoldedElements = int64_t{1} << 22;
  if (b * c * k * k * h * w <= kMaxUnfoldedElements) {
    const torch::Tensor shifted =
        F::unfold(f2, F::UnfoldFuncOptions({k, k}).padding(md)).view({b, c, k * k, h, w});
    return (f1.unsqueeze(2) * shifted).mean(1);
  }
  const torch::Tensor padded = torch::constant_pad_nd(f2, {md, md, md, md}, 0.0);
  std::vector<torch::Tensor> planes;
  planes.reserve(k * k);
  for (int dy = 0; dy < k; ++dy) {
    for (int dx = 0; dx < k; ++dx) {
      planes.push_back((f1 * padded.slice(2, dy, dy + h).slice(3, dx, dx + w)).mean(1));
    }
  }
  return torch::stack(planes, 1);
}

torch::Tensor Correlation(const torch::Tensor& f1, const torch::Tensor& f2, int md) {
  return LRelu(CostVolume(f1, f2, md));
}

torch::Tensor MatchLogits(const torch::Tensor& f1, const torch::Tensor& f2, int md) {
  // Inference: normalisation, volume, temperature and mask in one fused loop.
  if (UseInferenceKernel({&f1, &f2})) return VolumeKernel(f1, f2, md, true);
  const auto unit = F::NormalizeFuncOptions().dim(1).eps(1e-6);
  const torch::Tensor cosine = CostVolume(F::normalize(f1, unit), F::normalize(f2, unit), md) *
                               static_cast<double>(f1.size(1));
  // Candidates outside the image cannot be the match: candidate (dy, dx) of cell (y, x) is
  // inside when 0 <= y + dy < h and 0 <= x + dx < w.
  const int64_t h = f1.size(2), w = f1.size(3), k = 2 * md + 1;
  const auto ints = torch::TensorOptions().dtype(torch::kLong).device(f1.device());
  const torch::Tensor d = torch::arange(-md, md + 1, ints).view({k, 1});
  auto within = [&](int64_t n) {  // [shift, position]: position + shift lies in [0, n)
    const torch::Tensor moved = torch::arange(n, ints).view({1, n}) + d;
    return moved.ge(0) & moved.lt(n);
  };
  const torch::Tensor y_in = within(h), x_in = within(w);
  const torch::Tensor inside =
      (y_in.view({k, 1, h, 1}) & x_in.view({1, k, 1, w})).reshape({1, k * k, h, w});
  return (cosine / kMatchTemperature).masked_fill(inside.logical_not(), -1e4);
}

std::pair<torch::Tensor, torch::Tensor> SoftArgmaxFlow(const torch::Tensor& logits, int md) {
  const int64_t k = 2 * md + 1;
  if (logits.dim() != 4 || logits.size(1) != k * k) {
    throw std::invalid_argument("SoftArgmaxFlow: expected [B, " + std::to_string(k * k) +
                                ", h, w] logits");
  }
  if (UseInferenceKernel({&logits})) return SoftArgmaxKernel(logits, md);
  const torch::Tensor prob = torch::softmax(logits, 1);
  const torch::Tensor best = prob.argmax(1, true);
  const torch::Tensor by = best.div(k, "floor"), bx = best.remainder(k);
  torch::Tensor mass = torch::zeros_like(prob.select(1, 0).unsqueeze(1));
  torch::Tensor sx = torch::zeros_like(mass), sy = torch::zeros_like(mass);
  for (int oy = -1; oy <= 1; ++oy) {
    for (int ox = -1; ox <= 1; ++ox) {
      const torch::Tensor ny = by + oy, nx = bx + ox;
      const torch::Tensor valid = (ny.ge(0) & ny.lt(k) & nx.ge(0) & nx.lt(k)).to(prob.dtype());
      const torch::Tensor index = ny.clamp(0, k - 1) * k + nx.clamp(0, k - 1);
      const torch::Tensor p = prob.gather(1, index) * valid;
      mass = mass + p;
      sx = sx + p * (nx - md).to(prob.dtype());
      sy = sy + p * (ny - md).to(prob.dtype());
    }
  }
  return {torch::cat({sx, sy}, 1) / mass.clamp_min(1e-12), mass};
}

torch::Tensor Warp(const torch::Tensor& features, const torch::Tensor& flow) {
  const int64_t b = features.size(0), h = features.size(2), w = features.size(3);
  const auto opts = features.options();
  // Pixel-centre coordinates normalised for align_corners = false: (2 x + 1) / W - 1.
  const torch::Tensor xs = torch::arange(w, opts).view({1, 1, w}).expand({b, h, w});
  const torch::Tensor ys = torch::arange(h, opts).view({1, h, 1}).expand({b, h, w});
  const torch::Tensor gx = (2.0 * (xs + flow.select(1, 0)) + 1.0) / w - 1.0;
  const torch::Tensor gy = (2.0 * (ys + flow.select(1, 1)) + 1.0) / h - 1.0;
  const torch::Tensor grid = torch::stack({gx, gy}, 3);
  const auto sample = F::GridSampleFuncOptions()
                          .mode(torch::kBilinear)
                          .padding_mode(torch::kZeros)
                          .align_corners(false);
  const torch::Tensor warped = F::grid_sample(features, grid, sample);
  const torch::Tensor mask =
      F::grid_sample(torch::ones({b, 1, h, w}, opts), grid, sample).ge(0.9999).to(opts.dtype());
  return warped * mask;
}

torch::Tensor SpatialSoftmax(const torch::Tensor& logits) {
  const auto s = logits.sizes();
  return torch::softmax(logits.flatten(2), 2).view(s);
}

}  // namespace lhmap::nn
