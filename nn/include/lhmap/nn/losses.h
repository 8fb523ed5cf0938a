// Training losses (paper Sec. III-B/C, docs/network.md). Quaternions are (w, x, y, z).
#pragma once

#include <torch/torch.h>

#include <utility>
#include <vector>

namespace lhmap::nn {

struct LossOptions {
  double lambda = 1.0;          // L_p = L_t + lambda L_q (Eq. lamLoss); the paper's mapping net: 10
  bool learned_weights = true;  // Eq. LOSS_2 with the network's w_x, w_q instead of L_p
  double flow_weight = 1.0;     // weight of the masked flow end-point error (ours)
  double coarse_flow_weight = 0.5;  // weight of each coarse flow's error (flow_decoder
                                    // coarse_to_fine only)
  double match_weight = 1.0;        // weight of the matching loss (flow_decoder match only)
  double alpha = 0.6, beta = 0.4;   // Eq. LOSS_1 for the two stages of the LHMap network
  // LHMap network only (ours): weight of the heat's per-point target, the cross-entropy of the
  // heat against exp(-e / heat_target_scale_px) for the frozen localizer's flow error e at each
  // point (HeatFlowTargetLoss, docs/lhmap.md); 0 leaves Eq. LOSS_1 alone.
  double heat_target_weight = 0.0;
  double heat_target_scale_px = 1.0;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("lambda", lambda);
    v("learned_weights", learned_weights);
    v("flow_weight", flow_weight);
    v("coarse_flow_weight", coarse_flow_weight);
    v("match_weight", match_weight);
    v("alpha", alpha);
    v("beta", beta);
    v("heat_target_weight", heat_target_weight);
    v("heat_target_scale_px", heat_target_scale_px);
  }
  void Check() const;
};

/// Mean over the batch of the angle 2 atan2(|v|, |w|) of q_pred * q_gt^-1, radians.
torch::Tensor QuaternionAngleLoss(const torch::Tensor& q_pred, const torch::Tensor& q_gt);
/// Smooth-L1 of the translation, summed over x y z, mean over the batch.
torch::Tensor TranslationLoss(const torch::Tensor& t_pred, const torch::Tensor& t_gt);
/// L_t + lambda L_q.
torch::Tensor PoseLoss(const torch::Tensor& q_pred, const torch::Tensor& t_pred,
                       const torch::Tensor& q_gt, const torch::Tensor& t_gt, double lambda);
/// exp(-w_x) L_t + w_x + exp(-w_q) L_q + w_q (Eq. LOSS_2).
torch::Tensor LearnedWeightLoss(const torch::Tensor& l_t, const torch::Tensor& l_q,
                                const torch::Tensor& w_x, const torch::Tensor& w_q);
/// The end-point error |flow_pred - flow_gt| per pixel, [B, 1, H, W] from flows [B, 2, H, W].
torch::Tensor FlowEndPointError(const torch::Tensor& flow_pred, const torch::Tensor& flow_gt);
/// Mean end-point error |flow_pred - flow_gt| over pixels where mask > 0 (mask [B, 1, H, W]); 0
/// when the mask is empty.
torch::Tensor MaskedFlowEpe(const torch::Tensor& flow_pred, const torch::Tensor& flow_gt,
                            const torch::Tensor& mask);
/// A sparse flow target at a coarser level: the mean target over each factor x factor block's
/// masked pixels, and a mask of the blocks that hold one. flow_gt [B, 2, H, W], mask [B, 1, H, W],
/// H and W multiples of factor.
std::pair<torch::Tensor, torch::Tensor> PoolFlowTarget(const torch::Tensor& flow_gt,
                                                       const torch::Tensor& mask, int64_t factor);
/// Sum over the coarse flows (PoseNetOutput::coarse_flow_px, any number) of each one's masked
/// end-point error against the pooled target (PoolFlowTarget at its resolution); 0 for none.
torch::Tensor CoarseFlowEpe(const std::vector<torch::Tensor>& coarse_flow_px,
                            const torch::Tensor& flow_gt, const torch::Tensor& mask);

/// The matching loss of the `match` decoder: per cell of the logits' grid whose pooled flow
/// target (PoolFlowTarget) lies within the volume's reach and lands inside the grid, the
/// cross-entropy of softmax(logits) against the target's bilinear split over its four nearest
/// candidate displacements; the mean over those cells (0 when there are none). logits [B,
/// (2 md + 1)^2, h, w] (PoseNetOutput::match_logits), flow_gt [B, 2, H, W] in pixels, mask
/// [B, 1, H, W], H / h = W / w. With `base_px` ([B, 2, h, w], pixels; the fine level's
/// PoseNetOutput::fine_base_px) the candidates are relative to it: the target is the pooled flow
/// minus the base.
torch::Tensor MatchLoss(const torch::Tensor& logits, const torch::Tensor& flow_gt,
                        const torch::Tensor& mask, int max_displacement,
                        const torch::Tensor& base_px = {});

}  // namespace lhmap::nn
