// Fused inference kernels for the flow operations (private to lhmap::nn; docs/network.md,
// "Inference kernels"): loops over contiguous float CPU tensors that the compiler vectorises,
// standing in for LibTorch expressions where no gradient is wanted. Same numbers, less memory
// traffic.
#pragma once

#include <torch/torch.h>

#include <initializer_list>
#include <utility>

namespace lhmap::nn {

/// Whether the kernels can stand in for the LibTorch expressions on these inputs: float tensors on
/// the CPU, and no gradient wanted (they do not record autograd history).
bool UseInferenceKernel(std::initializer_list<const torch::Tensor*> inputs);
/// CostVolume (cosine false) or MatchLogits (cosine true) of contiguous [B, C, h, w] features.
torch::Tensor VolumeKernel(const torch::Tensor& f1, const torch::Tensor& f2, int md, bool cosine);
/// SoftArgmaxFlow of contiguous logits.
std::pair<torch::Tensor, torch::Tensor> SoftArgmaxKernel(const torch::Tensor& logits, int md);

}  // namespace lhmap::nn
