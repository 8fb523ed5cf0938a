#include "lhmap/nn/losses.h"

#include <stdexcept>

#include "lhmap/core/config.h"

namespace lhmap::nn {

void LossOptions::Check() const {
  CheckInRange("lambda", lambda, 0.0, 1e6);
  CheckInRange("flow_weight", flow_weight, 0.0, 1e6);
  CheckInRange("coarse_flow_weight", coarse_flow_weight, 0.0, 1e6);
  CheckInRange("match_weight", match_weight, 0.0, 1e6);
  CheckInRange("alpha", alpha, 0.0, 1.0);
  CheckInRange("beta", beta, 0.0, 1.0);
  CheckInRange("heat_target_weight", heat_target_weight, 0.0, 1e6);
  CheckInRange("heat_target_scale_px", heat_target_scale_px, 1e-3, 1e3);
}

torch::Tensor QuaternionAngleLoss(const torch::Tensor& q_pred, const torch::Tensor& q_gt) {
  // q_err = q_pred * conj(q_gt), Hamilton product in (w, x, y, z).
  const auto a = q_pred.unbind(1), b = q_gt.unbind(1);
  const torch::Tensor bw = b[0], bx = -b[1], by = -b[2], bz = -b[3];
  const torch::Tensor w = a[0] * bw - a[1] * bx - a[2] * by - a[3] * bz;
  const torch::Tensor x = a[0] * bx + a[1] * bw + a[2] * bz - a[3] * by;
  const torch::Tensor y = a[0] * by - a[1] * bz + a[2] * bw + a[3] * bx;
  const torch::Tensor z = a[0] * bz + a[1] * by - a[2] * bx + a[3] * bw;
  const torch::Tensor v = torch::sqrt(x * x + y * y + z * z + 1e-12);
  return (2.0 * torch::atan2(v, w.abs())).mean();
}

torch::Tensor TranslationLoss(const torch::Tensor& t_pred, const torch::Tensor& t_gt) {
  return torch::nn::functional::smooth_l1_loss(
             t_pred, t_gt, torch::nn::functional::SmoothL1LossFuncOptions().reduction(torch::kNone))
      .sum(1)
      .mean();
}

torch::Tensor PoseLoss(const torch::Tensor& q_pred, const torch::Tensor& t_pred,
                       const torch::Tensor& q_gt, const torch::Tensor& t_gt, double lambda) {
  return TranslationLoss(t_pred, t_gt) + lambda * QuaternionAngleLoss(q_pred, q_gt);
}

torch::Tensor LearnedWeightLoss(const torch::Tensor& l_t, const torch::Tensor& l_q,
                                const torch::Tensor& w_x, const torch::Tensor& w_q) {
  return (torch::exp(-w_x) * l_t + w_x + torch::exp(-w_q) * l_q + w_q).sum();
}

torch::Tensor FlowEndPointError(const torch::Tensor& flow_pred, const torch::Tensor& flow_gt) {
  return (flow_pred - flow_gt).pow(2).sum(1, true).add(1e-12).sqrt();
}

torch::Tensor MaskedFlowEpe(const torch::Tensor& flow_pred, const torch::Tensor& flow_gt,
                            const torch::Tensor& mask) {
  const torch::Tensor epe = FlowEndPointError(flow_pred, flow_gt);
  const torch::Tensor m = (mask > 0).to(flow_pred.dtype());
  return (epe * m).sum() / m.sum().clamp_min(1.0);
}

std::pair<torch::Tensor, torch::Tensor> PoolFlowTarget(const torch::Tensor& flow_gt,
                                                       const torch::Tensor& mask, int64_t factor) {
  namespace F = torch::nn::functional;
  const auto pool = F::AvgPool2dFuncOptions(factor).stride(factor);
  const torch::Tensor m = (mask > 0).to(flow_gt.dtype());
  const torch::Tensor count = F::avg_pool2d(m, pool);
  const torch::Tensor sum = F::avg_pool2d(flow_gt * m, pool);
  return {sum / count.clamp_min(1e-12), (count > 0).to(flow_gt.dtype())};
}

torch::Tensor CoarseFlowEpe(const std::vector<torch::Tensor>& coarse_flow_px,
                            const torch::Tensor& flow_gt, const torch::Tensor& mask) {
  torch::Tensor total = torch::zeros({}, flow_gt.options());
  for (const torch::Tensor& flow : coarse_flow_px) {
    const int64_t factor = flow_gt.size(2) / flow.size(2);
    const auto [target, level_mask] = PoolFlowTarget(flow_gt, mask, factor);
    total = total + MaskedFlowEpe(flow, target, level_mask);
  }
  return total;
}

torch::Tensor MatchLoss(const torch::Tensor& logits, const torch::Tensor& flow_gt,
                        const torch::Tensor& mask, int md, const torch::Tensor& base_px) {
  const int64_t b = logits.size(0), h = logits.size(2), w = logits.size(3), k = 2 * md + 1;
  if (logits.size(1) != k * k || flow_gt.size(2) % h != 0 ||
      flow_gt.size(2) / h * w != flow_gt.size(3)) {
    throw std::invalid_argument("MatchLoss: logits do not fit the flow target or the reach");
  }
  if (base_px.defined() && (base_px.size(0) != b || base_px.size(1) != 2 || base_px.size(2) != h ||
                            base_px.size(3) != w)) {
    throw std::invalid_argument("MatchLoss: the base flow does not fit the logits' grid");
  }
  const int64_t factor = flow_gt.size(2) / h;
  const auto [target_px, has_target] = PoolFlowTarget(flow_gt, mask, factor);
  const torch::Tensor relative = base_px.defined() ? target_px - base_px.detach() : target_px;
  const torch::Tensor d = relative / static_cast<double>(factor);  // cells
  const torch::Tensor dx = d.select(1, 0), dy = d.select(1, 1);    // [B, h, w]
  const auto opts = d.options();
  const torch::Tensor xs = torch::arange(w, opts).view({1, 1, w}).expand({b, h, w});
  const torch::Tensor ys = torch::arange(h, opts).view({1, h, 1}).expand({b, h, w});
  const torch::Tensor valid = has_target.select(1, 0).gt(0.5) & dx.abs().le(md) & dy.abs().le(md) &
                              (xs + dx).ge(0) & (xs + dx).le(w - 1) & (ys + dy).ge(0) &
                              (ys + dy).le(h - 1);
  // The bilinear split of (dx, dy) over the candidates (x0, y0) .. (x0 + 1, y0 + 1).
  const torch::Tensor x0 = torch::floor(dx).clamp(-md, md - 1);
  const torch::Tensor y0 = torch::floor(dy).clamp(-md, md - 1);
  const torch::Tensor fx = (dx - x0).clamp(0.0, 1.0), fy = (dy - y0).clamp(0.0, 1.0);
  const torch::Tensor base = ((y0 + md) * k + (x0 + md)).to(torch::kLong).clamp(0, k * k - 1);
  torch::Tensor target = torch::zeros_like(logits);
  const std::pair<int64_t, torch::Tensor> corners[] = {
      {0, (1 - fx) * (1 - fy)}, {1, fx * (1 - fy)}, {k, (1 - fx) * fy}, {k + 1, fx * fy}};
  for (const auto& [offset, weight] : corners) {
    target.scatter_add_(1, (base + offset).clamp(0, k * k - 1).unsqueeze(1), weight.unsqueeze(1));
  }
  const torch::Tensor ce = -(target * torch::log_softmax(logits, 1)).sum(1);
  const torch::Tensor m = valid.to(logits.dtype());
  return (ce * m).sum() / m.sum().clamp_min(1.0);
}

}  // namespace lhmap::nn
