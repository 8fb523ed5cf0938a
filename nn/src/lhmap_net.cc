#include "lhmap/nn/lhmap_net.h"

#include <stdexcept>
#include <vector>

#include "lhmap/core/config.h"

namespace lhmap::nn {
namespace F = torch::nn::functional;
namespace {

torch::Tensor LRelu(const torch::Tensor& x) { return torch::leaky_relu(x, 0.1); }

torch::nn::Conv2d Conv(int in, int out, int stride = 1) {
  return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).stride(stride).padding(1));
}

// For each ground-truth-view pixel, the flat index [B, H*W] of its point's perturbed-view pixel.
torch::Tensor InitPixelIndex(const torch::Tensor& gt_to_init, int64_t h, int64_t w) {
  const torch::Tensor px = gt_to_init.flatten(2);  // [B, 2, H*W]
  const torch::Tensor ix = px.select(1, 0).round().clamp(0, w - 1).to(torch::kLong);
  const torch::Tensor iy = px.select(1, 1).round().clamp(0, h - 1).to(torch::kLong);
  return iy * w + ix;
}

}  // namespace

void LHMapNetOptions::Check() const {
  if (heat_channels.size() != 4) throw std::invalid_argument("heat_channels must have 4 values");
  for (int c : heat_channels) CheckInRange("heat_channels", c, 1, 4096);
  CheckInRange("heat_out_channels", heat_out_channels, 1, 4096);
  CheckInRange("aux_channels", aux_channels, 1, 4096);
  CheckInRange("top_n", top_n, 1, 1e7);
}

std::string LHMapNetOptions::Fingerprint() const {
  std::string f = "heat";
  for (int c : heat_channels) f += " " + std::to_string(c);
  return f + " out " + std::to_string(heat_out_channels) + " aux " + std::to_string(aux_channels);
}

CheckpointIdentity LHMapNetIdentity(const LHMapNetOptions& options,
                                    const PoseNetOptions& localization) {
  return {"lhmap-lhmapnet-v1", localization.preset,
          options.Fingerprint() + " | " + localization.Fingerprint()};
}

LHMapNetImpl::LHMapNetImpl(const LHMapNetOptions& options, const PoseNetOptions& localization)
    : options_(options) {
  options_.Check();
  const auto& c = options_.heat_channels;
  // U-Net: full resolution, then 1/2, 1/4, 1/8; decoder back to full resolution.
  for (int l = 0; l < 4; ++l) {
    down_.push_back(register_module("heat_down" + std::to_string(l),
                                    Conv(l == 0 ? 1 : c[l - 1], c[l], l == 0 ? 1 : 2)));
  }
  for (int l = 3; l > 0; --l) {
    up_.push_back(register_module(
        "heat_up" + std::to_string(l),
        torch::nn::ConvTranspose2d(
            torch::nn::ConvTranspose2dOptions(c[l], c[l - 1], 4).stride(2).padding(1))));
    up_conv_.push_back(
        register_module("heat_upconv" + std::to_string(l), Conv(2 * c[l - 1], c[l - 1])));
  }
  heat_head_ = register_module("heat_head", Conv(c[0], options_.heat_out_channels));
  const int a = options_.aux_channels, md = localization.max_displacement;
  aux_rgb1_ = register_module("aux_rgb1", Conv(3, a, 2));
  aux_rgb2_ = register_module("aux_rgb2", Conv(a, a, 2));
  aux_depth1_ = register_module("aux_depth1", Conv(1, a, 2));
  aux_depth2_ = register_module("aux_depth2", Conv(a, a, 2));
  aux_embed_ = register_module("aux_embed",
                               Conv((2 * md + 1) * (2 * md + 1) + a, options_.heat_out_channels));
  aux_fc_ = register_module("aux_fc", torch::nn::Linear(options_.heat_out_channels, 512));
  aux_t_ = register_module("aux_t", torch::nn::Linear(512, 3));
  aux_q_ = register_module("aux_q", torch::nn::Linear(512, 4));
  localization_ = register_module("localization", PoseNet(localization));
}

LHMapNetOutput LHMapNetImpl::forward(const torch::Tensor& rgb, const torch::Tensor& init_depth,
                                     const torch::Tensor& gt_depth,
                                     const torch::Tensor& both_visible,
                                     const torch::Tensor& gt_to_init) {
  const int64_t b = rgb.size(0), h = rgb.size(2), w = rgb.size(3);
  // Stage 1: heat from the ground-truth depth alone (U-Net), softmax over all pixels per channel.
  std::vector<torch::Tensor> skips;
  torch::Tensor x = gt_depth * both_visible;
  for (auto& conv : down_) {
    x = LRelu(conv->forward(x));
    skips.push_back(x);
  }
  for (size_t k = 0; k < up_.size(); ++k) {
    x = LRelu(up_[k]->forward(x));
    x = LRelu(up_conv_[k]->forward(torch::cat({x, skips[skips.size() - 2 - k]}, 1)));
  }
  const torch::Tensor heat = SpatialSoftmax(heat_head_->forward(x));  // [B, C, H, W]
  LHMapNetOutput out;
  out.score = heat.sum(1, true);
  // Auxiliary pose: a flow embedding of the RGB against the perturbed depth at 1/4, pooled by the
  // heat (averaged to 1/4 and renormalised per channel).
  const torch::Tensor fr = LRelu(aux_rgb2_->forward(LRelu(aux_rgb1_->forward(rgb))));
  const torch::Tensor fd = LRelu(aux_depth2_->forward(LRelu(aux_depth1_->forward(init_depth))));
  const torch::Tensor embed = LRelu(aux_embed_->forward(
      torch::cat({Correlation(fr, fd, localization_->options().max_displacement), fr}, 1)));
  torch::Tensor heat4 = F::avg_pool2d(heat, F::AvgPool2dFuncOptions(4));
  heat4 = heat4 / heat4.sum({2, 3}, true).clamp_min(1e-12);
  const torch::Tensor v = (embed * heat4).sum({2, 3});
  const torch::Tensor hidden = LRelu(aux_fc_->forward(v));
  out.t0 = aux_t_->forward(hidden);
  out.q0 = F::normalize(aux_q_->forward(hidden), F::NormalizeFuncOptions().dim(1));

  // Selection: the top N of the score among pixels visible in both views (not differentiable,
  // as in the authors' code), carried to the perturbed view through gt_to_init.
  torch::NoGradGuard no_grad;
  const torch::Tensor masked = (out.score * both_visible).flatten(1);  // [B, H*W]
  const int64_t n = std::min<int64_t>(options_.top_n, h * w);
  const torch::Tensor top = std::get<1>(masked.topk(n, 1));
  out.selected_gt = torch::zeros({b, h * w}, rgb.options());
  out.selected_gt.scatter_(1, top, 1.0);
  out.selected_gt = (out.selected_gt * both_visible.flatten(1)).view({b, 1, h, w});
  out.selected_init = torch::zeros({b, h * w}, rgb.options());
  out.selected_init.scatter_add_(1, InitPixelIndex(gt_to_init, h, w), out.selected_gt.flatten(1));
  out.selected_init = out.selected_init.clamp_max(1.0).view({b, 1, h, w});
  const torch::Tensor selected_depth = (init_depth * out.selected_init).detach();
  // Stage 2: the localization network on the selected points only.
  {
    at::AutoGradMode enable(is_training());
    out.stage2 = localization_->forward(rgb, selected_depth);
  }
  return out;
}

torch::Tensor LHMapLoss(const LHMapNetOutput& out, const torch::Tensor& q_gt,
                        const torch::Tensor& t_gt, const LossOptions& o) {
  return o.alpha * PoseLoss(out.q0, out.t0, q_gt, t_gt, o.lambda) +
         o.beta * PoseLoss(out.stage2.rotation_wxyz, out.stage2.translation, q_gt, t_gt, o.lambda);
}

torch::Tensor HeatFlowTargetLoss(const torch::Tensor& score, const torch::Tensor& flow_px,
                                 const torch::Tensor& flow_gt, const torch::Tensor& flow_mask,
                                 const torch::Tensor& both_visible, const torch::Tensor& gt_to_init,
                                 double scale_px) {
  const int64_t b = score.size(0), h = score.size(2), w = score.size(3);
  const std::vector<int64_t> one = {b, 1, h, w}, two = {b, 2, h, w};
  if (score.sizes() != one || flow_px.sizes() != two || flow_gt.sizes() != two ||
      flow_mask.sizes() != one || both_visible.sizes() != one || gt_to_init.sizes() != two) {
    throw std::invalid_argument(
        "HeatFlowTargetLoss: score, flow, flow target, masks and gt_to_init must share [B, H, W]");
  }
  torch::Tensor target;
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor epe = FlowEndPointError(flow_px, flow_gt).flatten(1);
    const torch::Tensor index = InitPixelIndex(gt_to_init, h, w);
    const torch::Tensor has_target = (flow_mask.flatten(1) > 0).to(score.dtype()).gather(1, index);
    target = torch::exp(-epe.gather(1, index) / scale_px) * has_target * both_visible.flatten(1);
    target = target / target.sum(1, true).clamp_min(1e-12);
  }
  const torch::Tensor p = score.flatten(1) / score.flatten(1).sum(1, true).clamp_min(1e-12);
  return -(target * torch::log(p + 1e-12)).sum(1).mean();
}

}  // namespace lhmap::nn
