#include "inference_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include "lhmap/core/parallel.h"
#include "lhmap/core/vector_clones.h"
#include "lhmap/nn/pose_net.h"

namespace lhmap::nn {

// Whether the fused inference kernels below can stand in for the LibTorch expressions on these
// inputs: float tensors on the CPU, and no gradient wanted (they do not record autograd history).
bool UseInferenceKernel(std::initializer_list<const torch::Tensor*> inputs) {
  for (const torch::Tensor* t : inputs) {
    const bool grad = torch::GradMode::is_enabled() && t->requires_grad();
    if (grad || !t->device().is_cpu() || t->scalar_type() != torch::kFloat) return false;
  }
  return true;
}

namespace {

// The kernels below run their blocks on OpenMP's threads through ForEachBlock (core/parallel.h),
// not at::parallel_for: that template is compiled into this file, and without -fopenmp here
// (lhmap_nn is not an OpenMP target) it ran every block on the calling thread. Each block writes
// cells of its own, so the numbers do not depend on the number of threads.
constexpr int64_t kCellsPerNormBlock = 1024;  // InverseNorms
constexpr int64_t kRowsPerVolumeBlock = 1;    // VolumeKernel: one cell row (12, 24 or 48 a level)
constexpr int64_t kSoftArgmaxBlocksPerTask = 4;

// 1 / max(|f|, eps) per cell of a contiguous [B, C, h, w] float tensor (F::normalize's divisor),
// the squares summed in channel order: [B, h * w].
std::vector<float> InverseNorms(const torch::Tensor& f, float eps) {
  const int64_t b = f.size(0), c = f.size(1), plane = f.size(2) * f.size(3);
  const float* pf = f.data_ptr<float>();
  std::vector<float> inverse(static_cast<size_t>(b * plane), 0.0f);
  for (int64_t bi = 0; bi < b; ++bi) {
    ForEachBlock(plane, kCellsPerNormBlock, [&](int64_t, int64_t begin, int64_t end) {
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

// What VolumeRows reads and writes.
struct VolumeArgs {
  const float* a;          // f1, [B, C, h, w]
  const float* p;          // f2
  const float* inverse_a;  // [B, h * w] (cosine only)
  const float* inverse_b;
  float* out;  // [B, k * k, h, w]
  int64_t c, h, w, md;
  bool cosine;
};

// Rows [begin, end) of the B x h cell rows: for each candidate the products of the channels
// summed, in channel order, into the output row (a loop over x that the compiler vectorises: the
// same sums as one dot product per cell). `cosine`: MatchLogits' numbers, the sum times both
// cells' inverse norms and divided by the temperature, -1e4 for candidates outside the image;
// else CostVolume's, the sum over C, 0 outside. Every value of the rows is written.
LHMAP_VECTOR_CLONES void VolumeRows(const VolumeArgs& v, int64_t begin, int64_t end) {
  const int64_t c = v.c, h = v.h, w = v.w, md = v.md, k = 2 * md + 1, plane = h * w;
  const float outside = v.cosine ? -1e4f : 0.0f;
  const float inv_c = 1.0f / static_cast<float>(c);
  const float inv_temperature = static_cast<float>(1.0 / kMatchTemperature);
  for (int64_t row = begin; row < end; ++row) {
    const int64_t bi = row / h, y = row % h;
    const float* row_a = v.a + bi * c * plane + y * w;  // channel ch at row_a + ch * plane
    for (int64_t dy = -md; dy <= md; ++dy) {
      const int64_t y2 = y + dy;
      if (y2 < 0 || y2 >= h) {  // every candidate of this row lies outside the image
        for (int64_t dx = -md; dx <= md; ++dx) {
          float* row_out = v.out + ((bi * k * k + (dy + md) * k + (dx + md)) * h + y) * w;
          std::fill(row_out, row_out + w, outside);
        }
        continue;
      }
      const float* row_b = v.p + bi * c * plane + y2 * w;
      for (int64_t dx = -md; dx <= md; ++dx) {
        // Cells x in [x0, x0 + n) have their candidate x + dx inside the row.
        float* row_out = v.out + ((bi * k * k + (dy + md) * k + (dx + md)) * h + y) * w;
        const int64_t x0 = std::max<int64_t>(0, -dx);
        const int64_t n = std::max<int64_t>(0, std::min(w, w - dx) - x0);
        std::fill(row_out, row_out + std::min(x0, w), outside);
        std::fill(row_out + std::min(w, x0 + n), row_out + w, outside);
        if (n <= 0) continue;  // a reach beyond the row's width
        float* __restrict o = row_out + x0;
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
        if (v.cosine) {
          const float* __restrict ia = v.inverse_a + bi * plane + y * w + x0;
          const float* __restrict ib = v.inverse_b + bi * plane + y2 * w + x0 + dx;
          for (int64_t x = 0; x < n; ++x) o[x] = o[x] * (ia[x] * ib[x]) * inv_temperature;
        } else {
          for (int64_t x = 0; x < n; ++x) o[x] *= inv_c;
        }
      }
    }
  }
}

}  // namespace

// The volumes of CostVolume and MatchLogits in one pass over the features' rows (VolumeRows).
torch::Tensor VolumeKernel(const torch::Tensor& f1, const torch::Tensor& f2, int md, bool cosine) {
  const int64_t b = f1.size(0), c = f1.size(1), h = f1.size(2), w = f1.size(3);
  const int64_t k = 2 * md + 1;
  const torch::Tensor a = f1.contiguous();
  const torch::Tensor p = f2.contiguous();
  constexpr float kNormEps = 1e-6f;  // MatchLogits' F::normalize eps
  const std::vector<float> inverse_a = cosine ? InverseNorms(a, kNormEps) : std::vector<float>();
  const std::vector<float> inverse_b = cosine ? InverseNorms(p, kNormEps) : std::vector<float>();
  // VolumeRows writes every value (the candidates outside the image too): no fill first.
  torch::Tensor out = torch::empty({b, k * k, h, w}, f1.options());
  const VolumeArgs args{a.data_ptr<float>(),
                        p.data_ptr<float>(),
                        inverse_a.data(),
                        inverse_b.data(),
                        out.data_ptr<float>(),
                        c,
                        h,
                        w,
                        md,
                        cosine};
  ForEachBlock(b * h, kRowsPerVolumeBlock,
               [&](int64_t, int64_t begin, int64_t end) { VolumeRows(args, begin, end); });
  return out;
}

namespace {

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

constexpr int64_t kSoftArgmaxBlock = 64;

// What SoftArgmaxBlocks reads and writes.
struct SoftArgmaxArgs {
  const float* logits;  // [B, k * k, h, w]
  float* flow;          // [B, 2, h, w]
  float* mass;          // [B, 1, h, w]
  int64_t h, w, md, blocks_per_plane;
};

// Blocks [begin, end) of kSoftArgmaxBlock cells: the maximum over the candidates, its first
// candidate and the softmax's denominator as loops over a block's contiguous cells, which the
// compiler vectorises (nn/CMakeLists.txt compiles this file with -fno-trapping-math, without which
// GCC keeps these loops' selects as branches); then per cell the 3x3 window around the argmax.
LHMAP_VECTOR_CLONES void SoftArgmaxBlocks(const SoftArgmaxArgs& a, int64_t begin, int64_t end) {
  const int64_t md = a.md, k = 2 * md + 1, n = k * k, plane = a.h * a.w;
  float top[kSoftArgmaxBlock], denominator[kSoftArgmaxBlock];
  int32_t best[kSoftArgmaxBlock];
  for (int64_t block = begin; block < end; ++block) {
    const int64_t bi = block / a.blocks_per_plane;
    const int64_t i0 = (block % a.blocks_per_plane) * kSoftArgmaxBlock;
    const int64_t m = std::min(kSoftArgmaxBlock, plane - i0);
    const float* v =
        a.logits + bi * n * plane + i0;  // candidate s of cell i0 + j: v[s * plane + j]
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
      a.flow[(bi * 2) * plane + i] = sx / safe;
      a.flow[(bi * 2 + 1) * plane + i] = sy / safe;
      a.mass[bi * plane + i] = sum;
    }
  }
}

}  // namespace

// SoftArgmaxFlow's numbers, in blocks of cells (SoftArgmaxBlocks).
std::pair<torch::Tensor, torch::Tensor> SoftArgmaxKernel(const torch::Tensor& logits, int md) {
  const int64_t b = logits.size(0), h = logits.size(2), w = logits.size(3);
  const torch::Tensor l = logits.contiguous();
  torch::Tensor flow = torch::empty({b, 2, h, w}, logits.options());
  torch::Tensor mass = torch::empty({b, 1, h, w}, logits.options());
  const int64_t blocks_per_plane = (h * w + kSoftArgmaxBlock - 1) / kSoftArgmaxBlock;
  const SoftArgmaxArgs args{
      l.data_ptr<float>(), flow.data_ptr<float>(), mass.data_ptr<float>(), h, w, md,
      blocks_per_plane};
  ForEachBlock(b * blocks_per_plane, kSoftArgmaxBlocksPerTask,
               [&](int64_t, int64_t begin, int64_t end) { SoftArgmaxBlocks(args, begin, end); });
  return {flow, mass};
}

}  // namespace lhmap::nn
