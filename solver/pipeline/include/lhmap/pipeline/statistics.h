// Error and time statistics over localized frames (the paper's protocol, docs/localizer.md).
#pragma once

#include <array>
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

/// Per-frame milliseconds of one stage (`stage` null: the total), median and p95.
Quantiles TimeQuantiles(const std::vector<FrameRun>& frames, double StageTimes::*stage);

/// Linear-interpolated quantile q in [0, 1] (0 for none).
double Quantile(std::vector<double> values, double q);
double Mean(const std::vector<double>& values);

}  // namespace lhmap::pipeline
