// The online pose-regression network of LHMap-loc (paper Sec. III-C, the authors' CMRNet-derived
// code: shared/reference/peers.md), with two outputs added for lhmap's hybrid solver: a per-pixel
// flow and a per-pixel heat weight map (docs/network.md).
//
// Only this header and nn/src/*.cc see LibTorch types in lhmap; the rest of lhmap talks to the
// network through lhmap::nn functions that take and return plain data.
#pragma once

#include <torch/torch.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/nn/pose_net_options.h"

namespace lhmap::nn {

struct PoseNetOutput {
  torch::Tensor rotation_wxyz;  // [B, 4], unit quaternion (w, x, y, z): the correction applied
                                // to the projected cloud (docs/network.md)
  torch::Tensor translation;    // [B, 3], metres
  torch::Tensor flow_px;        // [B, 2, H, W], pixels: where each projected point should move
  // flow_decoder coarse_to_fine only (else empty): the 1/64 and 1/32 flows, [B, 2, H/64, W/64]
  // and [B, 2, H/32, W/32], in input pixels (supervised in training).
  std::vector<torch::Tensor> coarse_flow_px;
  // flow_decoder match only (else empty): the matching volume's logits, [B, (2 r + 1)^2, H/8,
  // W/8] with r = match_displacement, channel (dy + r)(2 r + 1) + (dx + r) for the image cell
  // (y + dy, x + dx) of depth cell (y, x) (supervised in training, MatchLoss).
  torch::Tensor match_logits;
  // flow_decoder match with match_refine_displacement r4 > 0 only (else empty): the fine level's
  // logits, [B, (2 r4 + 1)^2, H/4, W/4], candidates relative to fine_base_px, the 1/8 flow
  // resized to that grid ([B, 2, H/4, W/4], input pixels, detached); the flow_px is that base
  // plus the fine level's residual (supervised in training, MatchLoss with the base).
  torch::Tensor fine_match_logits, fine_base_px;
  // flow_decoder match with match_coarse_displacement r16 > 0 only (else empty): the coarse
  // level's logits, [B, (2 r16 + 1)^2, H/16, W/16], candidates as match_logits' (supervised in
  // training, MatchLoss). With FlowRequest::from_coarse, match_logits' candidates are relative to
  // this level's flow.
  torch::Tensor coarse_match_logits;
  torch::Tensor heat;  // [B, 1, H, W], sums to 1 over H x W: per-pixel residual weights
  // FlowRequest::input_size false only (else empty): flow_px and heat before their last step, on
  // the match decoder's last grid (H/4 x W/4 with its fine level, else H/8 x W/8): the flow in
  // input pixels and the confidence. flow_px is grid_flow_px resized bilinearly (half-pixel
  // centres) to H x W; heat is grid_confidence resized so, clamped at 0 and normalised to sum 1.
  torch::Tensor grid_flow_px, grid_confidence;
  torch::Tensor embedding_heat;  // [B, C, h, w], softmax over h x w per channel (attention)
  torch::Tensor w_x, w_q;        // learned loss weights (paper Eq. LOSS_2)
};

/// While one lives on a thread, PoseNet's inference convolutions on it go through LibTorch's
/// dispatch instead of straight to oneDNN (docs/network.md, "Convolutions at inference"): for
/// LibTorch's profiler, which counts the work of aten::conv2d but not of the oneDNN call
/// (benchmarks/network_benchmark). The numbers agree to float rounding.
class DispatchedConvolutions {
 public:
  DispatchedConvolutions();
  ~DispatchedConvolutions();
  DispatchedConvolutions(const DispatchedConvolutions&) = delete;
  DispatchedConvolutions& operator=(const DispatchedConvolutions&) = delete;

 private:
  bool before_;
};

/// Sample i's predicted correction as a Rigid3d (double, on the CPU):
/// gt_cam_from_map ~= correction * init_cam_from_map.
Rigid3d PredictedCorrection(const PoseNetOutput& out, int64_t i);

/// Correlation cost volume from shifted products: channel (dy + md)(2 md + 1) + (dx + md) holds
/// mean_c f1[c, y, x] * f2[c, y + dy, x + dx] (zero outside), then LeakyReLU(0.1), as the authors'
/// CUDA layer with kernel 1.
torch::Tensor Correlation(const torch::Tensor& f1, const torch::Tensor& f2, int max_displacement);
/// The cost volume without the LeakyReLU: channel (dy + md)(2 md + 1) + (dx + md) holds
/// mean_c f1[c, y, x] * f2[c, y + dy, x + dx] (zero outside).
torch::Tensor CostVolume(const torch::Tensor& f1, const torch::Tensor& f2, int max_displacement);
/// Matching logits of descriptors: the cosine similarity of each f1 cell's descriptor with the
/// f2 descriptors within max_displacement cells (CostVolume's channel order), divided by
/// kMatchTemperature. [B, C, h, w] x 2 -> [B, (2 md + 1)^2, h, w].
constexpr double kMatchTemperature = 0.1;
torch::Tensor MatchLogits(const torch::Tensor& f1, const torch::Tensor& f2, int max_displacement);
/// A flow (in cells, x then y) and its confidence from matching logits: the softmax-weighted mean
/// displacement over the 3x3 candidates around the most likely one, and the probability those 9
/// hold. logits [B, (2 md + 1)^2, h, w] -> flow [B, 2, h, w], confidence [B, 1, h, w] in [0, 1].
std::pair<torch::Tensor, torch::Tensor> SoftArgmaxFlow(const torch::Tensor& logits,
                                                       int max_displacement);
/// Bilinear warp of `features` by `flow` (pixels at that resolution), zero where the sample falls
/// outside (validity mask threshold 0.9999, as the authors' code).
torch::Tensor Warp(const torch::Tensor& features, const torch::Tensor& flow);
/// Softmax over the spatial positions of each channel: [B, C, H, W] -> same shape.
torch::Tensor SpatialSoftmax(const torch::Tensor& logits);

/// What PoseNetImpl::ForwardEncoded computes beyond the pose.
struct FlowRequest {
  bool flow = true;            // false: the pose alone; the flow outputs stay empty
  int match_displacement = 0;  // > 0: the 1/8 volume's reach for this call (0: the options'); it
                               // has no parameters, so any reach runs the same weights
  bool from_coarse = false;    // the 1/8 level matches around the 1/16 level's flow (needs
                               // match_coarse_displacement > 0): a reach of (r16 * 2 + r) 1/8
                               // cells for displacements beyond the 1/8 level's own
  // flow_decoder match only: false skips the fine (1/4) level, so the flow and its confidence are
  // the 1/8 level's (as for a network without match_refine_displacement).
  bool fine_level = true;
  // flow_decoder match only: false leaves flow_px and heat empty and fills grid_flow_px and
  // grid_confidence instead (the localizer resizes those itself, for less work than LibTorch's
  // resize of the whole input grid).
  bool input_size = true;
  // flow_decoder match only: false skips the coarse (1/16) level unless from_coarse needs it, and
  // coarse_match_logits stays empty (only training's loss reads those logits).
  bool coarse_logits = true;
};

class PoseNetImpl : public torch::nn::Module {
 public:
  explicit PoseNetImpl(const PoseNetOptions& options);
  /// rgb [B, 3, H, W] (ImageNet-normalised), depth [B, 1, H, W] (metres / 100, 0 = empty), with
  /// H, W the preset's input size.
  PoseNetOutput forward(const torch::Tensor& rgb, const torch::Tensor& depth);
  /// The image's feature pyramid alone (levels 1/2 .. 1/64), which does not depend on the depth:
  /// the localizer computes it once per frame and reuses it in every pass.
  std::vector<torch::Tensor> EncodeImage(const torch::Tensor& rgb);
  /// forward() with the image's pyramid from EncodeImage(); with the default request it gives the
  /// same outputs. Without `request.flow` only the pose (rotation, translation, embedding_heat,
  /// w_x, w_q) is computed (a localizer pass that takes the MLP pose).
  PoseNetOutput ForwardEncoded(const std::vector<torch::Tensor>& image_features,
                               const torch::Tensor& depth,
                               const FlowRequest& request = FlowRequest());
  /// For flow_decoder match: appends to EncodeImage's 6 levels the image's descriptors of the
  /// matching levels (1/8, then 1/4 and 1/16, undefined where the network has no such level),
  /// which depend on the image alone; ForwardEncoded then reuses them instead of computing them
  /// in every call, with the same outputs. No effect for other decoders or when already there.
  void AppendImageDescriptors(std::vector<torch::Tensor>* image_features);
  const PoseNetOptions& options() const { return options_; }

  /// Per convolution, its weights in oneDNN's blocked layout for inference (defined in
  /// pose_net.cc; docs/network.md, "Convolutions at inference").
  struct InferenceWeights;

 private:
  torch::nn::Sequential Level(int in, int out);
  torch::nn::Sequential Dense(int in);
  // A convolution's forward, one module's, a Sequential's: for inference straight to oneDNN with
  // the convolution's cached reordered weights.
  torch::Tensor ConvForward(torch::nn::Conv2dImpl& conv, const torch::Tensor& x);
  torch::Tensor ModuleForward(torch::nn::AnyModule& module, const torch::Tensor& x);
  torch::Tensor SequentialForward(torch::nn::Sequential& sequential, torch::Tensor x);

  PoseNetOptions options_;
  std::shared_ptr<InferenceWeights> inference_weights_;
  torch::nn::Sequential rgb_stem_{nullptr};
  std::vector<torch::nn::Sequential> rgb_levels_, depth_levels_;
  torch::nn::Sequential dense6_{nullptr}, dense5_{nullptr};
  torch::nn::Conv2d predict_flow6_{nullptr}, predict_flow5_{nullptr};
  torch::nn::ConvTranspose2d upflow6_{nullptr}, upfeat6_{nullptr}, convlast_{nullptr};
  torch::nn::ConvTranspose2d heat_up6_{nullptr}, heat_up5_{nullptr};
  torch::nn::Conv2d heat_conv6_{nullptr}, heat_conv5a_{nullptr}, heat_conv5b_{nullptr};
  torch::nn::Conv2d flow_reduce_{nullptr}, flow_fuse_{nullptr}, flow_out_{nullptr};
  torch::nn::Sequential match_rgb_{nullptr}, match_depth_{nullptr};      // flow_decoder match
  torch::nn::Sequential match_rgb4_{nullptr}, match_depth4_{nullptr};    // its fine level
  torch::nn::Sequential match_rgb16_{nullptr}, match_depth16_{nullptr};  // its coarse level
  torch::nn::Linear fc_{nullptr}, fc_t1_{nullptr}, fc_t2_{nullptr}, fc_q1_{nullptr},
      fc_q2_{nullptr};
  torch::Tensor w_x_, w_q_;
  int dense_out6_ = 0, dense_out5_ = 0;
};
TORCH_MODULE(PoseNet);

/// What a checkpoint says it holds: a format name per network kind, the preset, and an
/// architecture fingerprint that loading compares.
struct CheckpointIdentity {
  std::string format, preset, architecture;
};
CheckpointIdentity PoseNetIdentity(const PoseNetOptions& options);
/// Any lhmap network (see SaveCheckpoint / LoadCheckpoint for PoseNet).
void SaveModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id, int64_t step,
                          torch::optim::Optimizer* optimizer = nullptr);
int64_t LoadModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                             const CheckpointIdentity& id,
                             torch::optim::Optimizer* optimizer = nullptr);
/// The parameters alone of a checkpoint of format id.format into `module`, whatever its stored
/// architecture fingerprint, provided every parameter's shape matches (else FileError naming the
/// file and the parameter). A parameter the file does not hold is an error too, unless `missing`
/// is given: it then keeps its value and its name is appended there (a network with modules
/// added, e.g. the `match` decoder's descriptors, started from another's weights). Returns the
/// stored step.
int64_t LoadModuleWeights(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id,
                          std::vector<std::string>* missing = nullptr);

/// Writes a checkpoint atomically: a header (format, preset, architecture fingerprint, step) and
/// the parameters. `optimizer` (may be null) is stored too, for resuming training.
void SaveCheckpoint(const std::string& path, PoseNet& net, int64_t step,
                    torch::optim::Optimizer* optimizer = nullptr);
/// Loads parameters (and the optimizer state if given and stored) into `net`; returns the step.
/// Throws lhmap::FileError naming the file for a missing, truncated or foreign file, and when the
/// stored preset or architecture differs from `net`'s (both named).
int64_t LoadCheckpoint(const std::string& path, PoseNet& net,
                       torch::optim::Optimizer* optimizer = nullptr);

}  // namespace lhmap::nn
