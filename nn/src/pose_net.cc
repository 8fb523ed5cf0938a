#include "lhmap/nn/pose_net.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <unordered_map>
#include <vector>

#include "lhmap/core/checkpoint_file.h"
#include "lhmap/core/config.h"
#include "lhmap/core/io.h"

namespace lhmap::nn {
namespace F = torch::nn::functional;
namespace {

constexpr double kLeakySlope = 0.1;

// LeakyReLU(0.1) of a temporary (every call site passes a layer's fresh output): in place unless
// autograd needs the input, the same numbers without allocating and writing a second tensor.
torch::Tensor LRelu(torch::Tensor x, double slope = kLeakySlope) {
  if (torch::GradMode::is_enabled() && x.requires_grad()) return torch::leaky_relu(x, slope);
  return torch::leaky_relu_(x, slope);
}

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

thread_local bool g_dispatched_convolutions = false;  // DispatchedConvolutions

}  // namespace

// The reordered weights of each convolution, made at its first inference call and again when its
// weights change: another tensor, other storage (set_, as loading a checkpoint does) or an
// in-place change (LibTorch's version counter). The entry holds the weight it was made from, so
// that its storage cannot be freed and reused unseen.
struct PoseNetImpl::InferenceWeights {
  struct Entry {
    torch::Tensor source;  // the weight, shallow
    const void* data = nullptr;
    int64_t version = -1;
    torch::Tensor reordered;
  };
  std::mutex mutex;
  std::unordered_map<const torch::nn::Conv2dImpl*, Entry> entries;
};

// For inference (no autograd) on float CPU tensors a convolution calls oneDNN's directly, with
// its weights reordered once into oneDNN's blocked layout: LibTorch 1.13 sends a convolution of an
// input under 20480 values to its im2col path (ConvUtils' use_mkldnn), which takes up to 3.5x as
// long on the 1/32 and 1/64 maps here, and reorders the weights in every call (docs/network.md).
// Training keeps LibTorch's dispatch.
torch::Tensor PoseNetImpl::ConvForward(torch::nn::Conv2dImpl& conv, const torch::Tensor& x) {
  const auto& o = conv.options;
  const auto* padding = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  if (g_dispatched_convolutions || torch::GradMode::is_enabled() || !at::hasMKLDNN() ||
      !x.device().is_cpu() || x.scalar_type() != torch::kFloat || x.dim() != 4 ||
      !conv.weight.device().is_cpu() || conv.weight.scalar_type() != torch::kFloat ||
      padding == nullptr || !c10::holds_alternative<torch::enumtype::kZeros>(o.padding_mode())) {
    return conv.forward(x);
  }
  torch::Tensor weight;
  {
    const std::lock_guard<std::mutex> lock(inference_weights_->mutex);
    InferenceWeights::Entry& entry = inference_weights_->entries[&conv];
    const void* data = conv.weight.data_ptr();
    const int64_t version = conv.weight._version();
    if (!entry.reordered.defined() || !entry.source.is_same(conv.weight) || entry.data != data ||
        entry.version != version) {
      entry.reordered = at::mkldnn_reorder_conv2d_weight(
          conv.weight.contiguous().to_mkldnn(), *padding, o.stride(), o.dilation(), o.groups());
      entry.source = conv.weight;
      entry.data = data;
      entry.version = version;
    }
    weight = entry.reordered;
  }
  const c10::optional<torch::Tensor> bias =
      conv.bias.defined() ? c10::optional<torch::Tensor>(conv.bias) : c10::nullopt;
  return at::mkldnn_convolution(x.contiguous(), weight, bias, *padding, o.stride(), o.dilation(),
                                o.groups());
}

torch::Tensor PoseNetImpl::ModuleForward(torch::nn::AnyModule& module, const torch::Tensor& x) {
  if (auto conv = std::dynamic_pointer_cast<torch::nn::Conv2dImpl>(module.ptr())) {
    return ConvForward(*conv, x);
  }
  return module.forward(x);
}

torch::Tensor PoseNetImpl::SequentialForward(torch::nn::Sequential& sequential, torch::Tensor x) {
  bool fresh = false;  // whether x is a layer's own output (not the caller's tensor)
  for (auto& module : *sequential) {
    const auto leaky = std::dynamic_pointer_cast<torch::nn::LeakyReLUImpl>(module.ptr());
    if (fresh && leaky) {
      x = LRelu(std::move(x), leaky->options.negative_slope());  // in place where it can be
    } else {
      x = ModuleForward(module, x);
    }
    fresh = true;
  }
  return x;
}

torch::nn::Sequential PoseNetImpl::Level(int in, int out) {
  torch::nn::Sequential level;
  level->push_back(Conv(in, out, 2));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(kLeakySlope)));
  level->push_back(Conv(out, out));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(kLeakySlope)));
  level->push_back(Conv(out, out));
  level->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(kLeakySlope)));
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

PoseNetImpl::PoseNetImpl(const PoseNetOptions& options)
    : options_(options), inference_weights_(std::make_shared<InferenceWeights>()) {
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
      s->push_back(torch::nn::LeakyReLU(torch::nn::LeakyReLUOptions().negative_slope(kLeakySlope)));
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
  torch::Tensor x = LRelu(SequentialForward(rgb_stem_, rgb));
  for (int l = 0; l < 6; ++l) {
    x = SequentialForward(rgb_levels_[l], x);
    fr.push_back(x);
  }
  return fr;
}

namespace {
// EncodeImage's levels, and with AppendImageDescriptors the match decoder's image descriptors at
// these slots.
constexpr size_t kImageLevels = 6;
constexpr size_t kRgb8Slot = 6, kRgb4Slot = 7, kRgb16Slot = 8, kWithDescriptors = 9;
}  // namespace

void PoseNetImpl::AppendImageDescriptors(std::vector<torch::Tensor>* fr) {
  if (options_.flow_decoder != "match" || fr->size() != kImageLevels) return;
  const std::vector<torch::Tensor>& levels = *fr;
  torch::Tensor rgb8 = SequentialForward(match_rgb_, levels[2]);
  torch::Tensor rgb4 = match_rgb4_ ? SequentialForward(match_rgb4_, levels[1]) : torch::Tensor();
  torch::Tensor rgb16 = match_rgb16_ ? SequentialForward(match_rgb16_, levels[3]) : torch::Tensor();
  fr->push_back(std::move(rgb8));
  fr->push_back(std::move(rgb4));
  fr->push_back(std::move(rgb16));
}

PoseNetOutput PoseNetImpl::ForwardEncoded(const std::vector<torch::Tensor>& fr,
                                          const torch::Tensor& depth, const FlowRequest& request) {
  const int64_t h = depth.size(2), w = depth.size(3);
  const bool with_descriptors = fr.size() == kWithDescriptors && options_.flow_decoder == "match";
  if (h != options_.input_height || w != options_.input_width ||
      (fr.size() != kImageLevels && !with_descriptors) || fr[0].size(2) != (h + 1) / 2 ||
      fr[0].size(0) != depth.size(0)) {
    throw std::invalid_argument("PoseNet expects " + std::to_string(options_.input_height) + "x" +
                                std::to_string(options_.input_width) +
                                " inputs and the image's 6-level pyramid, got depth " +
                                std::to_string(h) + "x" + std::to_string(w));
  }
  std::vector<torch::Tensor> fd;
  torch::Tensor y = depth;
  for (int l = 0; l < 6; ++l) {
    y = SequentialForward(depth_levels_[l], y);
    fd.push_back(y);
  }
  const int md = options_.max_displacement;
  // PWC's DenseNet block: each conv's output appended to its input's channels. Without autograd
  // the block's channels are written into one tensor, each conv reading the channels before its
  // own (contiguous at batch 1), instead of a concatenation that copies them all again.
  auto dense = [this](torch::nn::Sequential& block, torch::Tensor t) {
    if (torch::GradMode::is_enabled() && t.requires_grad()) {
      for (auto& conv : *block) t = torch::cat({t, LRelu(ModuleForward(conv, t))}, 1);
      return t;
    }
    int64_t channels = t.size(1);
    for (auto& conv : *block) {
      channels += conv.get<torch::nn::Conv2d>()->options.out_channels();
    }
    torch::Tensor all = torch::empty({t.size(0), channels, t.size(2), t.size(3)}, t.options());
    int64_t filled = t.size(1);
    all.narrow(1, 0, filled).copy_(t);
    for (auto& conv : *block) {
      const torch::Tensor out = LRelu(ModuleForward(conv, all.narrow(1, 0, filled)));
      all.narrow(1, filled, out.size(1)).copy_(out);
      filled += out.size(1);
    }
    return all;
  };
  const bool c2f = options_.flow_decoder == "coarse_to_fine";
  const double scale = options_.flow_scale;
  PoseNetOutput out;
  torch::Tensor x5, flow5;
  if (!c2f) {
    // PWC level 6 (1/64): correlation, dense block, flow.
    const torch::Tensor x6 = dense(dense6_, Correlation(fr[5], fd[5], md));
    const torch::Tensor flow6 = ConvForward(*predict_flow6_, x6);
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
    const torch::Tensor flow6 = ConvForward(*predict_flow6_, x6);
    const torch::Tensor base5 = Resize(flow6, {fd[4].size(2), fd[4].size(3)});
    const torch::Tensor warped5 = Warp(fr[4], base5 * (scale / 32.0));
    x5 = dense(dense5_, torch::cat({Correlation(fd[4], warped5, md), fd[4],
                                    upflow6_->forward(flow6), upfeat6_->forward(x6)},
                                   1));
    flow5 = ConvForward(*predict_flow5_, x5) + base5;
    out.coarse_flow_px = {flow6 * scale, flow5 * scale};
  }
  // Flow embedding E at 1/16.
  const torch::Tensor embedding = LRelu(convlast_->forward(x5));
  // Heat H from the depth features alone, softmax over space per channel (Sec. III-C).
  torch::Tensor heat = LRelu(heat_up6_->forward(fd[5]));
  heat = LRelu(ConvForward(*heat_conv6_, torch::cat({heat, fd[4]}, 1)));
  heat = LRelu(heat_up5_->forward(heat));
  heat = LRelu(ConvForward(*heat_conv5a_, torch::cat({heat, fd[3]}, 1)));
  const torch::Tensor heat_logits = ConvForward(*heat_conv5b_, heat);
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
  if (!request.input_size && options_.flow_decoder != "match") {
    throw std::invalid_argument("PoseNet: FlowRequest::input_size false needs flow_decoder match");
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
    // The image's descriptors of a level: appended by AppendImageDescriptors, or computed here.
    auto image_descriptors = [&](size_t slot, torch::nn::Sequential& head, size_t level) {
      return with_descriptors ? fr[slot] : SequentialForward(head, fr[level]);
    };
    if (r16 > 0 && (request.coarse_logits || request.from_coarse)) {
      // The coarse level (1/16): supervised in training; with from_coarse its flow, resized to the
      // 1/8 grid and detached, warps the 1/8 image descriptors, as the 1/8 flow does the fine
      // level's.
      out.coarse_match_logits = MatchLogits(SequentialForward(match_depth16_, fd[3]),
                                            image_descriptors(kRgb16Slot, match_rgb16_, 3), r16);
      if (request.from_coarse) {
        const auto [cells16, confidence16] = SoftArgmaxFlow(out.coarse_match_logits, r16);
        const double cell16 = static_cast<double>(h) / static_cast<double>(fd[3].size(2));
        coarse_base = Resize(cells16 * (cell16 / cell), eighth).detach();
        coarse_confidence = Resize(confidence16, eighth);
      }
    }
    torch::Tensor rgb8 = image_descriptors(kRgb8Slot, match_rgb_, 2);
    if (coarse_base.defined()) rgb8 = Warp(rgb8, coarse_base);
    out.match_logits = MatchLogits(SequentialForward(match_depth_, fd[2]), rgb8, r);
    auto [cells, confidence] = SoftArgmaxFlow(out.match_logits, r);
    if (coarse_base.defined()) {
      cells = coarse_base + cells;
      confidence = coarse_confidence * confidence;
    }
    const int r4 = request.fine_level ? options_.match_refine_displacement : 0;
    if (r4 > 0) {
      // The fine level: at 1/4, the image descriptors warped by the (detached) 1/8 flow are
      // matched again within r4 cells; the flow is the coarse one plus that residual, the
      // confidence the product of both levels'.
      const std::vector<int64_t> quarter = {fd[1].size(2), fd[1].size(3)};
      const double cell4 = static_cast<double>(h) / static_cast<double>(quarter[0]);
      const torch::Tensor base = Resize(cells * (cell / cell4), quarter).detach();  // 1/4 cells
      out.fine_base_px = base * cell4;
      out.fine_match_logits =
          MatchLogits(SequentialForward(match_depth4_, fd[1]),
                      Warp(image_descriptors(kRgb4Slot, match_rgb4_, 1), base), r4);
      const auto [residual, fine_confidence] = SoftArgmaxFlow(out.fine_match_logits, r4);
      cells = base + residual;
      confidence = Resize(confidence, quarter) * fine_confidence;
      cell = cell4;
    }
    if (!request.input_size) {
      out.grid_flow_px = cells * cell;
      out.grid_confidence = confidence;
      return out;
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

DispatchedConvolutions::DispatchedConvolutions() : before_(g_dispatched_convolutions) {
  g_dispatched_convolutions = true;
}
DispatchedConvolutions::~DispatchedConvolutions() { g_dispatched_convolutions = before_; }

Rigid3d PredictedCorrection(const PoseNetOutput& out, int64_t i) {
  const auto q = out.rotation_wxyz[i].to(torch::kCPU).to(torch::kDouble).contiguous();
  const auto t = out.translation[i].to(torch::kCPU).to(torch::kDouble).contiguous();
  const double* qd = q.data_ptr<double>();
  const double* td = t.data_ptr<double>();
  return Rigid3d(Eigen::Quaterniond(qd[0], qd[1], qd[2], qd[3]).normalized(),
                 Eigen::Vector3d(td[0], td[1], td[2]));
}

}  // namespace lhmap::nn
