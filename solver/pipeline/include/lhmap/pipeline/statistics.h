// Error and time statistics over localized frames (the paper's protocol, docs/localizer.md).
#pragma once

#include <array>
#include <utility>
#include <vector>

#include "lhmap/pipeline/frames.h"

namespace lhmap::pipeline {

/// Error statistics of one pass (or the initial poses) over all frames.
struct PassStats {
  double mean_t_m = 0, median_t_m = 0, mean_r_deg = 0, median_r_deg = 0;
  double failure_4m = 0, failure_3m = 0;  // fraction of frames with translation error > 4 / 3 m
  // Per axis of the error est * gt^-1 (docs/localizer.md): the median |t_x|, |t_y|, |t_z| (m; x
  // right, y down, z forward) and the median |r_x|, |r_y|, |r_z| of its rotation vector (deg;
  // pitch, yaw, roll).
  std::array<double, 3> median_abs_t_m = {0, 0, 0}, median_abs_r_deg = {0, 0, 0};
  int frames = 0;
};

struct Quantiles {
  double median = 0, p95 = 0;
};

/// Statistics of pass `pass` (0: initial) over `frames`; `before_edge_alignment`: the last pass's
/// pose before its edge alignment where one ran.
PassStats ComputePassStats(const std::vector<FrameRun>& frames, int pass,
                           bool before_edge_alignment = false);

/// How well the reported covariances describe the errors, over the frames flagged successful: each
/// frame's normalized estimation error squared (NEES) e^T C^-1 e, e = Minus(estimate, truth) in
/// the tangent of docs/conventions.md and C its result's covariance. For covariances that describe
/// the errors (6 degrees of freedom) the median is 5.35 and 95% lie within 12.59; larger NEES
/// means a covariance that claims more than the estimate holds.
struct CovarianceConsistency {
  int frames = 0;          // flagged successful with a positive-definite covariance
  double median_nees = 0;  // 0 for no frames
  double within_95 = 0;    // share of them with NEES <= kNees95
};
constexpr double kNeesMedian = 5.348;  // the chi-square distribution's with 6 degrees of freedom
constexpr double kNees95 = 12.592;     // its 95% quantile

/// The NEES of one frame's final estimate; NaN where it stopped early (no covariance) or its
/// covariance is not positive definite.
double FrameNees(const FrameRun& run);
CovarianceConsistency ComputeCovarianceConsistency(const std::vector<FrameRun>& frames);

/// How many frames were not flagged successful, per status (in EnumNames' order; a status no
/// frame has is left out): why a run's other frames failed their checks.
std::vector<std::pair<LocalizationStatus, int>> NotFlaggedByStatus(
    const std::vector<FrameRun>& frames);

/// Per-frame milliseconds of one stage (`stage` null: the total), median and p95.
Quantiles TimeQuantiles(const std::vector<FrameRun>& frames, double StageTimes::*stage);

/// Linear-interpolated quantile q in [0, 1] (0 for none).
double Quantile(std::vector<double> values, double q);
double Mean(const std::vector<double>& values);

}  // namespace lhmap::pipeline
