// The offline LHMap generation network (paper Sec. III-B; the authors' CMRNet_single_mapping,
// shared/reference/peers.md): it learns which map points are worth keeping (docs/network.md).
//
// Stage 1: a heat U-Net on the ground-truth depth alone, a softmax over all pixels per channel;
// the heat pools an auxiliary flow embedding (RGB against the perturbed depth) into a pose (t0,
// q0). Selection: the channel-summed heat, masked to the points that are visible in both views,
// keeps the top N pixels; they are carried to the perturbed view. Stage 2: the localization network
// (PoseNet) on the perturbed depth masked to those points gives (t1, q1).
// Loss: alpha L_p(t0, q0) + beta L_p(t1, q1) (Eq. LOSS_1).
#pragma once

#include "lhmap/nn/losses.h"
#include "lhmap/nn/pose_net.h"

namespace lhmap::nn {

struct LHMapNetOptions {
  std::vector<int> heat_channels = {8, 16, 32, 64};  // U-Net levels 1 .. 1/8
  int heat_out_channels = 64;                        // heat channels at full resolution
  int aux_channels = 32;                             // auxiliary features at 1/4
  int top_n = 5000;                                  // points kept per frame

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("heat_channels", heat_channels);
    v("heat_out_channels", heat_out_channels);
    v("aux_channels", aux_channels);
    v("top_n", top_n);
  }
  void Check() const;
  std::string Fingerprint() const;
};

struct LHMapNetOutput {
  torch::Tensor score;          // [B, 1, H, W] channel-summed heat at the ground-truth view
  torch::Tensor selected_gt;    // [B, 1, H, W] 1 at the selected ground-truth pixels
  torch::Tensor selected_init;  // [B, 1, H, W] 1 at the same points in the perturbed view
  torch::Tensor q0, t0;         // stage 1 pose (w, x, y, z)
  PoseNetOutput stage2;         // stage 2 on the selected points
};

class LHMapNetImpl : public torch::nn::Module {
 public:
  LHMapNetImpl(const LHMapNetOptions& options, const PoseNetOptions& localization);
  /// rgb [B,3,H,W]; init_depth: the full local map at the perturbed pose; gt_depth: the same points
  /// at the ground truth, kept only where `both_visible` [B,1,H,W] is 1 (the point wins the
  /// z-buffer in both views); gt_to_init [B,2,H,W]: for those pixels, the perturbed-view pixel (x,
  /// y) of the same point.
  LHMapNetOutput forward(const torch::Tensor& rgb, const torch::Tensor& init_depth,
                         const torch::Tensor& gt_depth, const torch::Tensor& both_visible,
                         const torch::Tensor& gt_to_init);
  const LHMapNetOptions& options() const { return options_; }
  PoseNet& localization() { return localization_; }

 private:
  LHMapNetOptions options_;
  std::vector<torch::nn::Conv2d> down_, up_conv_;
  std::vector<torch::nn::ConvTranspose2d> up_;
  torch::nn::Conv2d heat_head_{nullptr};
  torch::nn::Conv2d aux_rgb1_{nullptr}, aux_rgb2_{nullptr}, aux_depth1_{nullptr},
      aux_depth2_{nullptr}, aux_embed_{nullptr};
  torch::nn::Linear aux_fc_{nullptr}, aux_t_{nullptr}, aux_q_{nullptr};
  PoseNet localization_{nullptr};
};
TORCH_MODULE(LHMapNet);

/// Checkpoint identity: format lhmap-lhmapnet-v1, the localization preset, both fingerprints.
CheckpointIdentity LHMapNetIdentity(const LHMapNetOptions& options,
                                    const PoseNetOptions& localization);

/// alpha L_p(t0, q0) + beta L_p(t1, q1) with L_p = L_t + lambda L_q (Eq. LOSS_1).
torch::Tensor LHMapLoss(const LHMapNetOutput& out, const torch::Tensor& q_gt,
                        const torch::Tensor& t_gt, const LossOptions& options);

/// The heat's per-point target (ours, docs/lhmap.md): `flow_px` [B,2,H,W] is the frozen
/// localizer's flow on the full perturbed depth and `flow_gt`, `flow_mask` its target there; each
/// point visible in both views gets the weight exp(-e / scale_px) for its end-point error e (read
/// at its perturbed-view pixel, gt_to_init), normalised over the frame. Returns the mean over the
/// batch of the cross-entropy of the heat, `score` [B,1,H,W] normalised over the pixels, against
/// that distribution: least when the heat spreads evenly over the points whose flow is right.
/// Throws std::invalid_argument when the shapes do not fit.
torch::Tensor HeatFlowTargetLoss(const torch::Tensor& score, const torch::Tensor& flow_px,
                                 const torch::Tensor& flow_gt, const torch::Tensor& flow_mask,
                                 const torch::Tensor& both_visible, const torch::Tensor& gt_to_init,
                                 double scale_px);

}  // namespace lhmap::nn
