#include "lhmap/pipeline/statistics.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace lhmap::pipeline {
namespace {

// Minus(estimate, truth) of docs/conventions.md: the rotation vector (rad) and the translation of
// estimate * truth^-1.
Vector6d TangentError(const Rigid3d& estimate, const Rigid3d& truth) {
  const Rigid3d err = estimate * truth.Inverse();
  Vector6d e;
  e << QuaternionToRotationVector(err.rotation), err.translation;
  return e;
}

}  // namespace

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - lo) * (v[hi] - v[lo]);
}

double FrameNees(const FrameRun& run) {
  const LocalizationResult& r = run.result;
  // A run that stopped early keeps a zero covariance, which fails the factorization.
  const Eigen::LLT<Matrix6d> llt(r.covariance);
  if (!r.covariance.allFinite() || llt.info() != Eigen::Success) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const Vector6d e = TangentError(r.cam_from_map, run.gt_cam_from_map);
  return e.dot(llt.solve(e));
}

CovarianceConsistency ComputeCovarianceConsistency(const std::vector<FrameRun>& frames) {
  std::vector<double> nees;
  for (const FrameRun& f : frames) {
    if (!f.result.success) continue;
    const double x = FrameNees(f);
    if (std::isfinite(x)) nees.push_back(x);
  }
  CovarianceConsistency c;
  c.frames = static_cast<int>(nees.size());
  c.median_nees = Quantile(nees, 0.5);
  if (!nees.empty()) {
    c.within_95 = std::count_if(nees.begin(), nees.end(), [](double x) { return x <= kNees95; }) /
                  static_cast<double>(nees.size());
  }
  return c;
}

std::vector<std::pair<LocalizationStatus, int>> NotFlaggedByStatus(
    const std::vector<FrameRun>& frames) {
  std::vector<std::pair<LocalizationStatus, int>> counts;
  for (const auto& named : EnumNames(LocalizationStatus{})) {
    const LocalizationStatus status = named.first;  // C++17 lambdas cannot capture a binding
    const int n =
        static_cast<int>(std::count_if(frames.begin(), frames.end(), [&](const FrameRun& f) {
          return !f.result.success && f.result.status == status;
        }));
    if (n > 0) counts.emplace_back(status, n);
  }
  return counts;
}

Quantiles TimeQuantiles(const std::vector<FrameRun>& frames, double StageTimes::*stage) {
  std::vector<double> ms;
  for (const FrameRun& f : frames) {
    ms.push_back(1000.0 * (stage ? f.result.times.*stage : f.result.times.total()));
  }
  return {Quantile(ms, 0.5), Quantile(ms, 0.95)};
}

PassStats ComputePassStats(const std::vector<FrameRun>& frames, int pass,
                           bool before_edge_alignment) {
  PassStats s;
  std::vector<double> t, r;
  std::array<std::vector<double>, 3> t_axis, r_axis;
  for (const FrameRun& f : frames) {
    Rigid3d estimate = PoseAfter(f, pass);
    const auto& passes = f.result.passes;
    if (before_edge_alignment && pass > 0 && static_cast<size_t>(pass) == passes.size() &&
        passes.back().edge_alignment_ran) {
      estimate = passes.back().before_edge_alignment;
    }
    const PoseError e = ComputePoseError(estimate, f.gt_cam_from_map);
    t.push_back(e.translation_m);
    r.push_back(e.rotation_deg);
    const Vector6d err = TangentError(estimate, f.gt_cam_from_map);
    for (int k = 0; k < 3; ++k) {
      t_axis[k].push_back(std::abs(err[3 + k]));
      r_axis[k].push_back(std::abs(err[k] * (180.0 / M_PI)));
    }
  }
  for (int k = 0; k < 3; ++k) {
    s.median_abs_t_m[k] = Quantile(t_axis[k], 0.5);
    s.median_abs_r_deg[k] = Quantile(r_axis[k], 0.5);
  }
  s.frames = static_cast<int>(frames.size());
  s.mean_t_m = Mean(t);
  s.median_t_m = Quantile(t, 0.5);
  s.mean_r_deg = Mean(r);
  s.median_r_deg = Quantile(r, 0.5);
  if (!t.empty()) {
    s.failure_4m = std::count_if(t.begin(), t.end(), [](double x) { return x > 4.0; }) /
                   static_cast<double>(t.size());
    s.failure_3m = std::count_if(t.begin(), t.end(), [](double x) { return x > 3.0; }) /
                   static_cast<double>(t.size());
  }
  return s;
}

}  // namespace lhmap::pipeline
