#include "lhmap/nn/pose_net.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "lhmap/core/checkpoint_file.h"
#include "lhmap/core/config.h"
#include "lhmap/core/io.h"

namespace lhmap::nn {
namespace F = torch::nn::functional;
namespace {

constexpr char kCheckpointFormat[] = "lhmap-posenet-v1";

torch::Tensor LRelu(const torch::Tensor& x) { return torch::leaky_relu(x, 0.1); }

torch::nn::Conv2d Conv(int in, int out, int stride = 1) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1));
}

torch::nn::ConvTranspose2d Deconv(int in, int out) {
  return torch::nn::ConvTranspose2d(
      torch::nn::ConvTranspose2dOptions(in, out, 4).stride(2).padding(1));
}

// Bilinear resize of a [B, C, h, w] tensor to `size`.
torch::Tensor Resize(const torch::Tensor& x, std::vector<int64_t> size) {
  return F::interpolate(
      x, F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(false));
}

// A [B, 1, h, w] weight map resized to `size`, clamped at 0 and normalised to sum 1 per sample.
torch::Tensor NormalisedWeights(const torch::Tensor& weights, std::vector<int64_t> size) {
  const torch::Tensor full = Resize(weights, std::move(size)).clamp_min(0.0);
  return full / full.sum({2, 3}, true).clamp_min(1e-12);
}

// Whether the fused inference kernels below can stand in for the LibTorch expressions on these
// inputs: float tensors on the CPU, and no gradient wanted (they do not record autograd history).
bool UseInferenceKernel(std::initializer_list<const torch::Tensor*> inputs) {
  for (const torch::Tensor* t : inputs) {
    const bool grad = torch::GradMode::is_enabled() && t->requires_grad();
    if (grad || !t->device().is_cpu() || t->scalar_type() != torch::kFloat) return false;
  }
  return true;
}

// 1 / max(|f|, eps) per cell of a contiguous [B, C, h, w] float tensor (F::normalize's divisor),
// the squares summed in channel order: [B, h * w].
std::vector<float> InverseNorms(const torch::Tensor& f, float eps) {
  const int64_t b = f.size(0), c = f.size(1), plane = f.size(2) * f.size(3);
  const float* pf = f.data_ptr<float>();
  std::vector<float> inverse(static_cast<size_t>(b * plane), 0.0f);
  for (int64_t bi = 0; bi < b; ++bi) {
    at::parallel_for(0, plane, 1024, [&](int64_t begin, int64_t end) {
      float* __restrict sum = inverse.data() + bi * plane;
      for (int64_t ch = 0; ch < c; ++ch) {
        const float* __restrict v = pf + (bi * c + ch) * plane;
        for (int64_t i = begin; i < end; ++i) sum[i] += v[i] * v[i];
      }
      for (int64_t i = begin; i < end; ++i) sum[i] = 1.0f / std::max(std::sqrt(sum[i]), eps);
    });
  }
  return inverse;
}

// The volumes of CostVolume and MatchLogits in one pass over the features' rows. For each cell row
// and candidate the products of the channels are summed, in channel order, into the output row: a
// loop over x that the compiler vectorises (the same sums as one dot product per cell). `cosine`:
// MatchLogits' numbers, the sum times both cells' inverse norms and divided by the temperature,
// -1e4 for candidates outside the image; else CostVolume's, the sum over C, 0 outside.
torch::Tensor VolumeKernel(const torch::Tensor& f1, const torch::Tensor& f2, int md, bool cosine) {
  const int64_t b = f1.size(0), c = f1.size(1), h = f1.size(2), w = f1.size(3);
  const int64_t k = 2 * md + 1;
  const torch::Tensor a = f1.contiguous();
  const torch::Tensor p = f2.contiguous();
  constexpr float kNormEps = 1e-6f;  // MatchLogits' F::normalize eps
  const std::vector<float> inverse_a = cosine ? InverseNorms(a, kNormEps) : std::vector<float>();
  const std::vector<float> inverse_b = cosine ? InverseNorms(p, kNormEps) : std::vector<float>();
  torch::Tensor out = cosine ? torch::full({b, k * k, h, w}, -1e4, f1.options())
                             : torch::zeros({b, k * k, h, w}, f1.options());
  const float* pa = a.data_ptr<float>();
  const float* pp = p.data_ptr<float>();
  float* po = out.data_ptr<float>();
  const float inv_c = 1.0f / static_cast<float>(c);
  const float inv_temperature = static_cast<float>(1.0 / kMatchTemperature);
  const int64_t plane = h * w;
  at::parallel_for(0, b * h, 1, [&](int64_t begin, int64_t end) {
    for (int64_t row = begin; row < end; ++row) {
      const int64_t bi = row / h, y = row % h;
      const float* row_a = pa + bi * c * plane + y * w;  // channel ch at row_a + ch * plane
      for (int64_t dy = -md; dy <= md; ++dy) {
        const int64_t y2 = y + dy;
        if (y2 < 0 || y2 >= h) continue;
        const float* row_b = pp + bi * c * plane + y2 * w;
        for (int64_t dx = -md; dx <= md; ++dx) {
          // Cells x in [x0, x0 + n) have their candidate x + dx inside the row.
          const int64_t x0 = std::max<int64_t>(0, -dx), n = std::min(w, w - dx) - x0;
          if (n <= 0) continue;  // a reach beyond the row's width
          float* __restrict o = po + ((bi * k * k + (dy + md) * k + (dx + md)) * h + y) * w + x0;
          for (int64_t x = 0; x < n; ++x) o[x] = 0.0f;
          const float* first_a = row_a + x0;
          const float* first_b = row_b + x0 + dx;
          int64_t ch = 0;
          for (; ch + 2 <= c; ch += 2) {  // two channels per sweep, added in channel order
            const float* __restrict a0 = first_a + ch * plane;
            const float* __restrict a1 = a0 + plane;
            const float* __restrict b0 = first_b + ch * plane;
            const float* __restrict b1 = b0 + plane;
            for (int64_t x = 0; x < n; ++x) o[x] = (o[x] + a0[x] * b0[x]) + a1[x] * b1[x];
          }
          for (; ch < c; ++ch) {
            const float* __restrict a0 = first_a + ch * plane;
            const float* __restrict b0 = first_b + ch * plane;
            for (int64_t x = 0; x < n; ++x) o[x] += a0[x] * b0[x];
          }
          if (cosine) {
            const float* __restrict ia = inverse_a.data() + bi * plane + y * w + x0;
            const float* __restrict ib = inverse_b.data() + bi * plane + y2 * w + x0 + dx;
            for (int64_t x = 0; x < n; ++x) o[x] = o[x] * (ia[x] * ib[x]) * inv_temperature;
          } else {
            for (int64_t x = 0; x < n; ++x) o[x] *= inv_c;
          }
        }
      }
    }
  });
  return out;
}

// exp(x) for the softmax's shifted logits (x <= 0) in branch-free float arithmetic that the
// compiler vectorises: 2^n exp(r) with n = x / ln 2 rounded to nearest, r = x - n ln 2 (ln 2 split
// in two for exactness, |r| <= ln 2 / 2) and exp(r) by its degree-6 Taylor polynomial (relative
// error below 2e-7, about one float ulp). Below -87, where 2^n would leave float's normal range,
// it gives exp(-87) = 1.6e-38 (the softmax's masked candidates, at -1e4, count as that instead of
// 0: nothing at float precision beside the maximum's 1).
inline float ExpNonPositive(float x) {
  const float clamped = std::max(x, -87.0f);
  const int32_t n = static_cast<int32_t>(clamped * 1.44269504f - 0.5f);  // truncates toward 0
  const float fn = static_cast<float>(n);
  const float r = (clamped - fn * 0.693145751953125f) - fn * 1.428606765330187e-6f;
  const float poly =
      1.0f +
      r * (1.0f + r * (0.5f + r * (1.0f / 6.0f + r * (1.0f / 24.0f +
                                                      r * (1.0f / 120.0f + r * (1.0f / 720.0f))))));
  const int32_t bits = (n + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof(scale));
  return poly * scale;
}

// SoftArgmaxFlow's numbers, in blocks of cells: the maximum over the candidates, its first
// candidate and the softmax's denominator as loops over a block's contiguous cells, which the
// compiler vectorises (nn/CMakeLists.txt compiles this file with -fno-trapping-math, without which
// GCC keeps these loops' selects as branches); then per cell the 3x3 window around the argmax.
std::pair<torch::Tensor, torch::Tensor> SoftArgmaxKernel(const torch::Tensor& logits, int md) {
  const int64_t b = logits.size(0), h = logits.size(2), w = logits.size(3), k = 2 * md + 1;
  const int64_t n = k * k, plane = h * w;
  const torch::Tensor l = logits.contiguous();
  torch::Tensor flow = torch::empty({b, 2, h, w}, logits.options());
  torch::Tensor mass = torch::empty({b, 1, h, w}, logits.options());
  const float* pl = l.data_ptr<float>();
  float* pf = flow.data_ptr<float>();
  float* pm = mass.data_ptr<float>();
  constexpr int64_t kBlock = 64;
  const int64_t blocks_per_plane = (plane + kBlock - 1) / kBlock;
  at::parallel_for(0, b * blocks_per_plane, 4, [&](int64_t begin, int64_t end) {
    float top[kBlock], denominator[kBlock];
    int32_t best[kBlock];
    for (int64_t block = begin; block < end; ++block) {
      const int64_t bi = block / blocks_per_plane;
      const int64_t i0 = (block % blocks_per_plane) * kBlock;
      const int64_t m = std::min(kBlock, plane - i0);
      const float* v = pl + bi * n * plane + i0;  // candidate s of cell i0 + j at v[s * plane + j]
      for (int64_t j = 0; j < m; ++j) {
        top[j] = v[j];
        best[j] = 0;
        denominator[j] = 0.0f;
      }
      for (int64_t s = 1; s < n; ++s) {
        const float* __restrict vs = v + s * plane;
        for (int64_t j = 0; j < m; ++j) top[j] = vs[j] > top[j] ? vs[j] : top[j];
      }
      // The first candidate that reaches the maximum: the last one found going backwards.
      for (int32_t s = static_cast<int32_t>(n) - 1; s >= 0; --s) {
        const float* __restrict vs = v + s * plane;
        for (int64_t j = 0; j < m; ++j) best[j] = vs[j] == top[j] ? s : best[j];
      }
      for (int64_t s = 0; s < n; ++s) {
        const float* __restrict vs = v + s * plane;
        for (int64_t j = 0; j < m; ++j) denominator[j] += ExpNonPositive(vs[j] - top[j]);
      }
      for (int64_t j = 0; j < m; ++j) {
        const int64_t by = best[j] / k, bx = best[j] % k;
        float sum = 0.0f, sx = 0.0f, sy = 0.0f;
        for (int64_t ny = std::max<int64_t>(0, by - 1); ny <= std::min(k - 1, by + 1); ++ny) {
          for (int64_t nx = std::max<int64_t>(0, bx - 1); nx <= std::min(k - 1, bx + 1); ++nx) {
            const float q = ExpNonPositive(v[(ny * k + nx) * plane + j] - top[j]) / denominator[j];
            sum += q;
            sx += q * static_cast<float>(nx - md);
            sy += q * static_cast<float>(ny - md);
          }
        }
        const float safe = std::max(sum, 1e-12f);
        const int64_t i = i0 + j;
        pf[(bi * 2) * plane + i] = sx / safe;
        pf[(bi * 2 + 1) * plane + i] = sy / safe;
        pm[bi * plane + i] = sum;
      }
    }
  });
  return {flow, mass};
}

}  // namespace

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

torch::nn::Sequential PoseNetImpl::Level(int in, int out) {
  torch::nn::Sequential level;
  level->push_back(Conv(in, out, 2));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.1)));
  level->push_back(Conv(out, out));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.1)));
  level->push_back(Conv(out, out));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.1)));
  return level;
}

// PWC's DenseNet block is a concatenation; kept as a list of convs applied in forward().
torch::nn::Sequential PoseNetImpl::Dense(int in) {
  torch::nn::Sequential dense;
  int channels = in;
  for (int c : options_.dense_channels) {
    dense->push_back(Conv(channels, c));
    channels += c;
  }
  return dense;
}

PoseNetImpl::PoseNetImpl(const PoseNetOptions& options) : options_(options) {
  options_.Check();
  const auto& c = options_.encoder_channels;
  rgb_stem_ = register_module("rgb_stem", torch::nn::Sequential(Conv(3, options_.stem_channels)));
  for (int l = 0; l < 6; ++l) {
    rgb_levels_.push_back(register_module("rgb_level" + std::to_string(l + 1),
                                          Level(l == 0 ? options_.stem_channels : c[l - 1], c[l])));
    depth_levels_.push_back(
        register_module("depth_level" + std::to_string(l + 1), Level(l == 0 ? 1 : c[l - 1], c[l])));
  }
  const int md = options_.max_displacement;
  const int corr = (2 * md + 1) * (2 * md + 1);
  int dense_sum = 0;
  for (int d : options_.dense_channels) dense_sum += d;
  dense_out6_ = corr + dense_sum;
  dense_out5_ = corr + c[4] + 4 + dense_sum;
  dense6_ = register_module("dense6", Dense(corr));
  predict_flow6_ = register_module("predict_flow6", Conv(dense_out6_, 2));
  upflow6_ = register_module("upflow6", Deconv(2, 2));
  upfeat6_ = register_module("upfeat6", Deconv(dense_out6_, 2));
  dense5_ = register_module("dense5", Dense(corr + c[4] + 4));
  predict_flow5_ = register_module("predict_flow5", Conv(dense_out5_, 2));
  convlast_ = register_module("convlast", Deconv(dense_out5_, options_.embedding_channels));
  const int e = options_.embedding_channels;
  heat_up6_ = register_module("heat_up6", Deconv(c[5], c[4]));
  heat_conv6_ = register_module("heat_conv6", Conv(2 * c[4], c[4]));
  heat_up5_ = register_module("heat_up5", Deconv(c[4], c[3]));
  heat_conv5a_ = register_module("heat_conv5a", Conv(2 * c[3], std::max(1, e / 2)));
  heat_conv5b_ = register_module("heat_conv5b", Conv(std::max(1, e / 2), e));
  if (options_.flow_decoder == "match") {
    // Descriptors at 1/8 for the matching volume, one small head per modality.
    auto head = [](int in, int mc) {
      torch::nn::Sequential s;
      s->push_back(Conv(in, mc));
      s->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(0.1)));
      s->push_back(Conv(mc, mc));
      return s;
    };
    match_rgb_ = register_module("match_rgb", head(c[2], options_.match_channels));
    match_depth_ = register_module("match_depth", head(c[2], options_.match_channels));
    if (options_.match_refine_displacement > 0) {
      // The fine level's descriptors at 1/4.
      const int mc4 = options_.match_refine_channels;
      match_rgb4_ = register_module("match_rgb4", head(c[1], mc4));
      match_depth4_ = register_module("match_depth4", head(c[1], mc4));
    }
    if (options_.match_coarse_displacement > 0) {
      // The coarse level's descriptors at 1/16.
      const int mc16 = options_.match_coarse_channels;
      match_rgb16_ = register_module("match_rgb16", head(c[3], mc16));
      match_depth16_ = register_module("match_depth16", head(c[3], mc16));
    }
  } else {
    const int fh = options_.flow_head_channels;
    flow_reduce_ = register_module("flow_reduce", Conv(e, fh));
    flow_fuse_ = register_module("flow_fuse", Conv(fh + 2 * c[1], fh));
    flow_out_ = register_module("flow_out", Conv(fh, 2));
  }
  const int hidden = options_.mlp_hidden;
  fc_ = register_module("fc", torch::nn::Linear(e, hidden));
  fc_t1_ = register_module("fc_t1", torch::nn::Linear(hidden, std::max(1, hidden / 2)));
  fc_t2_ = register_module("fc_t2", torch::nn::Linear(std::max(1, hidden / 2), 3));
  fc_q1_ = register_module("fc_q1", torch::nn::Linear(hidden, std::max(1, hidden / 2)));
  fc_q2_ = register_module("fc_q2", torch::nn::Linear(std::max(1, hidden / 2), 4));
  w_x_ = register_parameter("w_x", torch::zeros({1}));
  w_q_ = register_parameter("w_q", torch::full({1}, -2.5));
}

PoseNetOutput PoseNetImpl::forward(const torch::Tensor& rgb, const torch::Tensor& depth) {
  const int64_t h = rgb.size(2), w = rgb.size(3);
  if (h != options_.input_height || w != options_.input_width) {
    throw std::invalid_argument("PoseNet expects " + std::to_string(options_.input_height) + "x" +
                                std::to_string(options_.input_width) + " inputs, got rgb " +
                                std::to_string(h) + "x" + std::to_string(w));
  }
  return ForwardEncoded(EncodeImage(rgb), depth, FlowRequest());
}

std::vector<torch::Tensor> PoseNetImpl::EncodeImage(const torch::Tensor& rgb) {
  // Feature pyramid (levels 1/2 .. 1/64), 3x3 convs with LeakyReLU(0.1), no batch norm.
  std::vector<torch::Tensor> fr;
  torch::Tensor x = LRelu(rgb_stem_->forward(rgb));
  for (int l = 0; l < 6; ++l) {
    x = rgb_levels_[l]->forward(x);
    fr.push_back(x);
  }
  return fr;
}

PoseNetOutput PoseNetImpl::ForwardEncoded(const std::vector<torch::Tensor>& fr,
                                          const torch::Tensor& depth, const FlowRequest& request) {
  const int64_t h = depth.size(2), w = depth.size(3);
  if (h != options_.input_height || w != options_.input_width || fr.size() != 6 ||
      fr[0].size(2) != (h + 1) / 2 || fr[0].size(0) != depth.size(0)) {
    throw std::invalid_argument("PoseNet expects " + std::to_string(options_.input_height) + "x" +
                                std::to_string(options_.input_width) +
                                " inputs and the image's 6-level pyramid, got depth " +
                                std::to_string(h) + "x" + std::to_string(w));
  }
  std::vector<torch::Tensor> fd;
  torch::Tensor y = depth;
  for (int l = 0; l < 6; ++l) {
    y = depth_levels_[l]->forward(y);
    fd.push_back(y);
  }
  const int md = options_.max_displacement;
  auto dense = [](torch::nn::Sequential& block, torch::Tensor t) {
    for (auto& conv : *block) t = torch::cat({t, LRelu(conv.forward(t))}, 1);
    return t;
  };
  const bool c2f = options_.flow_decoder == "coarse_to_fine";
  const double scale = options_.flow_scale;
  PoseNetOutput out;
  torch::Tensor x5, flow5;
  if (!c2f) {
    // PWC level 6 (1/64): correlation, dense block, flow.
    const torch::Tensor x6 = dense(dense6_, Correlation(fr[5], fd[5], md));
    const torch::Tensor flow6 = predict_flow6_->forward(x6);
    const torch::Tensor up_flow6 = upflow6_->forward(flow6);
    const torch::Tensor up_feat6 = upfeat6_->forward(x6);
    // Level 5 (1/32): the depth features warped by the upsampled flow, correlation again.
    const torch::Tensor warped5 = Warp(fd[4], up_flow6);
    x5 =
        dense(dense5_, torch::cat({Correlation(fr[4], warped5, md), fr[4], up_flow6, up_feat6}, 1));
  } else {
    // PWC-Net's decoder on the depth image's grid, where the flow lives: at each level the image
    // features warped by the coarser flow are correlated with the depth features. Flows are in
    // input pixels / flow_scale at every level (PWC-Net's convention).
    const torch::Tensor x6 = dense(dense6_, Correlation(fd[5], fr[5], md));
    const torch::Tensor flow6 = predict_flow6_->forward(x6);
    const torch::Tensor base5 = Resize(flow6, {fd[4].size(2), fd[4].size(3)});
    const torch::Tensor warped5 = Warp(fr[4], base5 * (scale / 32.0));
    x5 = dense(dense5_, torch::cat({Correlation(fd[4], warped5, md), fd[4],
                                    upflow6_->forward(flow6), upfeat6_->forward(x6)},
                                   1));
    flow5 = predict_flow5_->forward(x5) + base5;
    out.coarse_flow_px = {flow6 * scale, flow5 * scale};
  }
  // Flow embedding E at 1/16.
  const torch::Tensor embedding = LRelu(convlast_->forward(x5));
  // Heat H from the depth features alone, softmax over space per channel (Sec. III-C).
  torch::Tensor heat = LRelu(heat_up6_->forward(fd[5]));
  heat = LRelu(heat_conv6_->forward(torch::cat({heat, fd[4]}, 1)));
  heat = LRelu(heat_up5_->forward(heat));
  heat = LRelu(heat_conv5a_->forward(torch::cat({heat, fd[3]}, 1)));
  const torch::Tensor heat_logits = heat_conv5b_->forward(heat);
  const torch::Tensor attention = SpatialSoftmax(heat_logits);
  // V = sum over h x w of E * softmax(H), then MLP_t and MLP_q.
  const torch::Tensor v = (embedding * attention).sum({2, 3});
  const torch::Tensor hidden = LRelu(fc_->forward(v));
  out.translation = fc_t2_->forward(LRelu(fc_t1_->forward(hidden)));
  out.rotation_wxyz = F::normalize(fc_q2_->forward(LRelu(fc_q1_->forward(hidden))),
                                   F::NormalizeFuncOptions().dim(1));
  out.embedding_heat = attention;
  out.w_x = w_x_;
  out.w_q = w_q_;
  if (!request.flow) return out;
  if (request.from_coarse &&
      (options_.flow_decoder != "match" || options_.match_coarse_displacement <= 0)) {
    throw std::invalid_argument(
        "PoseNet: from_coarse needs a coarse matching level (flow_decoder match and "
        "match_coarse_displacement > 0)");
  }
  if (options_.flow_decoder == "match") {
    // The flow read off the 1/8 matching volume (cells of 8 input pixels); the per-pixel weights
    // are its confidence (the probability near the match).
    const int r =
        request.match_displacement > 0 ? request.match_displacement : options_.match_displacement;
    const std::vector<int64_t> eighth = {fd[2].size(2), fd[2].size(3)};
    double cell = static_cast<double>(h) / static_cast<double>(eighth[0]);
    const int r16 = options_.match_coarse_displacement;
    torch::Tensor coarse_base, coarse_confidence;  // 1/8 cells; from_coarse only
    if (r16 > 0) {
      // The coarse level (1/16): supervised in training; with from_coarse its flow, resized to the
      // 1/8 grid and detached, warps the 1/8 image descriptors, as the 1/8 flow does the fine
      // level's.
      out.coarse_match_logits =
          MatchLogits(match_depth16_->forward(fd[3]), match_rgb16_->forward(fr[3]), r16);
      if (request.from_coarse) {
        const auto [cells16, confidence16] = SoftArgmaxFlow(out.coarse_match_logits, r16);
        const double cell16 = static_cast<double>(h) / static_cast<double>(fd[3].size(2));
        coarse_base = Resize(cells16 * (cell16 / cell), eighth).detach();
        coarse_confidence = Resize(confidence16, eighth);
      }
    }
    torch::Tensor rgb8 = match_rgb_->forward(fr[2]);
    if (coarse_base.defined()) rgb8 = Warp(rgb8, coarse_base);
    out.match_logits = MatchLogits(match_depth_->forward(fd[2]), rgb8, r);
    auto [cells, confidence] = SoftArgmaxFlow(out.match_logits, r);
    if (coarse_base.defined()) {
      cells = coarse_base + cells;
      confidence = coarse_confidence * confidence;
    }
    const int r4 = options_.match_refine_displacement;
    if (r4 > 0) {
      // The fine level: at 1/4, the image descriptors warped by the (detached) 1/8 flow are
      // matched again within r4 cells; the flow is the coarse one plus that residual, the
      // confidence the product of both levels'.
      const std::vector<int64_t> quarter = {fd[1].size(2), fd[1].size(3)};
      const double cell4 = static_cast<double>(h) / static_cast<double>(quarter[0]);
      const torch::Tensor base = Resize(cells * (cell / cell4), quarter).detach();  // 1/4 cells
      out.fine_base_px = base * cell4;
      out.fine_match_logits =
          MatchLogits(match_depth4_->forward(fd[1]), Warp(match_rgb4_->forward(fr[1]), base), r4);
      const auto [residual, fine_confidence] = SoftArgmaxFlow(out.fine_match_logits, r4);
      cells = base + residual;
      confidence = Resize(confidence, quarter) * fine_confidence;
      cell = cell4;
    }
    out.flow_px = Resize(cells * cell, {h, w});
    out.heat = NormalisedWeights(confidence, {h, w});
    return out;
  }
  // Added: per-pixel flow at 1/4 from E and both 1/4 feature maps, upsampled to pixels. With the
  // coarse-to-fine decoder the image features are warped by the 1/32 flow and the head predicts
  // a correction to it.
  const std::vector<int64_t> quarter = {fr[1].size(2), fr[1].size(3)};
  torch::Tensor f = Resize(LRelu(flow_reduce_->forward(embedding)), quarter);
  if (!c2f) {
    f = LRelu(flow_fuse_->forward(torch::cat({f, fr[1], fd[1]}, 1)));
    out.flow_px = Resize(flow_out_->forward(f), {h, w}) * scale;
  } else {
    const torch::Tensor base = Resize(flow5, quarter);
    const torch::Tensor warped = Warp(fr[1], base * (scale / 4.0));
    f = LRelu(flow_fuse_->forward(torch::cat({f, warped, fd[1]}, 1)));
    out.flow_px = Resize(flow_out_->forward(f) + base, {h, w}) * scale;
  }
  // Added: per-pixel heat weights, the channel-mean heat logits softmax-normalised over space.
  out.heat = NormalisedWeights(SpatialSoftmax(heat_logits.mean(1, true)), {h, w});
  return out;
}

void SaveModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id, int64_t step,
                          torch::optim::Optimizer* optimizer) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model;
  module.save(model);
  archive.write("model", model);
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive state;
    optimizer->save(state);
    archive.write("optimizer", state);
  }
  std::ostringstream payload;
  archive.save_to(payload);
  WriteCheckpointFile(path, {id.format, id.preset, id.architecture, step}, payload.str());
}

namespace {

std::string FirstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

// Module::load, except that what the archive lacks keeps its value and is listed in `missing`.
void LoadPresent(torch::serialize::InputArchive& archive, torch::nn::Module& module,
                 const std::string& prefix, std::vector<std::string>* missing) {
  for (auto& p : module.named_parameters(/*recurse=*/false)) {
    if (!archive.try_read(p.key(), p.value())) missing->push_back(prefix + p.key());
  }
  for (auto& b : module.named_buffers(/*recurse=*/false)) {
    if (!archive.try_read(b.key(), b.value(), /*is_buffer=*/true)) {
      missing->push_back(prefix + b.key());
    }
  }
  for (const auto& child : module.named_children()) {
    torch::serialize::InputArchive sub;
    if (archive.try_read(child.key(), sub)) {
      LoadPresent(sub, *child.value(), prefix + child.key() + ".", missing);
    } else {
      for (const auto& p : child.value()->named_parameters()) {
        missing->push_back(prefix + child.key() + "." + p.key());
      }
    }
  }
}

int64_t LoadArchive(const std::string& path, torch::nn::Module& module,
                    const CheckpointIdentity& id, bool compare_architecture,
                    torch::optim::Optimizer* optimizer, std::vector<std::string>* missing) {
  // The header and its checksum are checked before LibTorch sees a byte: LibTorch 1.13's archive
  // reader crashes on some damaged archives (tests/fuzz/corpus/checkpoint).
  std::string payload;
  const CheckpointHeader header = ReadCheckpointFile(path, &payload);
  if (header.format != id.format) {
    throw FileError(path + ": not a checkpoint of this network (expected format " + id.format +
                    ", file has " + header.format + ")");
  }
  if (compare_architecture && header.architecture != id.architecture) {
    throw FileError(path + ": checkpoint is preset '" + header.preset + "' (" +
                    header.architecture + "), the network is preset '" + id.preset + "' (" +
                    id.architecture + ")");
  }
  // Module::load replaces each parameter with the stored tensor whatever its shape, so the shapes
  // are compared after loading (they always match when the fingerprints do).
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : module.named_parameters()) {
    shapes.emplace_back(p.key(), p.value().sizes().vec());
  }
  // LibTorch throws c10::Error, torch::jit::ErrorReport and others on archives it cannot read
  // (found by tests/fuzz/fuzz_checkpoint): every one becomes a FileError naming the file.
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(payload.data(), payload.size());
    torch::serialize::InputArchive model;
    archive.read("model", model);
    if (missing != nullptr) {
      LoadPresent(model, module, "", missing);
    } else {
      module.load(model);
    }
    if (optimizer != nullptr) {
      torch::serialize::InputArchive state;
      if (archive.try_read("optimizer", state)) optimizer->load(state);
    }
  } catch (const c10::Error& e) {
    throw FileError(path + ": checkpoint is damaged (" + FirstLine(e.what_without_backtrace()) +
                    ")");
  } catch (const std::exception& e) {
    throw FileError(path + ": checkpoint is damaged (" + FirstLine(e.what()) + ")");
  }
  const auto loaded = module.named_parameters();
  for (const auto& [name, sizes] : shapes) {
    if (missing != nullptr && std::find(missing->begin(), missing->end(), name) != missing->end()) {
      continue;
    }
    const torch::Tensor* p = loaded.find(name);
    if (p == nullptr || p->sizes().vec() != sizes) {
      throw FileError(path + ": parameter " + name +
                      " has another shape in the checkpoint than in the network (architecture " +
                      header.architecture + ")");
    }
  }
  return header.step;
}

}  // namespace

int64_t LoadModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                             const CheckpointIdentity& id, torch::optim::Optimizer* optimizer) {
  return LoadArchive(path, module, id, true, optimizer, nullptr);
}

int64_t LoadModuleWeights(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id, std::vector<std::string>* missing) {
  return LoadArchive(path, module, id, false, nullptr, missing);
}

CheckpointIdentity PoseNetIdentity(const PoseNetOptions& options) {
  return {kCheckpointFormat, options.preset, options.Fingerprint()};
}

void SaveCheckpoint(const std::string& path, PoseNet& net, int64_t step,
                    torch::optim::Optimizer* optimizer) {
  SaveModuleCheckpoint(path, *net, PoseNetIdentity(net->options()), step, optimizer);
}

int64_t LoadCheckpoint(const std::string& path, PoseNet& net, torch::optim::Optimizer* optimizer) {
  return LoadModuleCheckpoint(path, *net, PoseNetIdentity(net->options()), optimizer);
}

Rigid3d PredictedCorrection(const PoseNetOutput& out, int64_t i) {
  const auto q = out.rotation_wxyz[i].to(torch::kCPU).to(torch::kDouble).contiguous();
  const auto t = out.translation[i].to(torch::kCPU).to(torch::kDouble).contiguous();
  const double* qd = q.data_ptr<double>();
  const double* td = t.data_ptr<double>();
  return Rigid3d(Eigen::Quaterniond(qd[0], qd[1], qd[2], qd[3]).normalized(),
                 Eigen::Vector3d(td[0], td[1], td[2]));
}

}  // namespace lhmap::nn
