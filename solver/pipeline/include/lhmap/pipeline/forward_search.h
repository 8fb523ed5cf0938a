// The forward search (docs/localizer.md, "The forward search"): before one pass, the estimate is
// moved along the camera's forward axis to where the network's flow is smallest. The network's
// direct pose hardly corrects the forward axis, and on real frames the flow's solve rarely passes
// its inlier check (docs/real_frames.md), but the flow's size still tells how far the projected map
// is from the image: the median flow over a scan of forward offsets has its minimum near the
// truth. YAML section `forward_search`.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace lhmap::pipeline {

struct ForwardSearchOptions {
  int before_pass = 0;   // 0: off; k (1 .. localizer.passes): before pass k
  double range_m = 2.0;  // offsets -range_m .. +range_m along the camera's forward axis
  double step_m = 0.25;
  int smoothing = 2;  // the scores averaged over +-smoothing neighbouring offsets
  /// A pick at either end of the scan (the shortest flow at -range_m or +range_m, so its minimum
  /// may lie beyond the range) leaves the success flag false (status forward_search_at_end);
  /// the estimate is kept either way (docs/localizer.md, "The forward search").
  bool unflag_at_range_end = true;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("before_pass", before_pass);
    v("range_m", range_m);
    v("step_m", step_m);
    v("smoothing", smoothing);
    v("unflag_at_range_end", unflag_at_range_end);
  }
  void Check() const;  // LocalizerOptions::Check also needs before_pass <= localizer.passes
};

/// The scan's offsets (m): 0, +-step_m, +-2 step_m, ... within range_m, in increasing order.
std::vector<double> ForwardSearchOffsets(const ForwardSearchOptions& options);

/// Whether `shift_m` is the scan's first or its last offset (false for a scan of one offset).
bool AtEndOfScan(const ForwardSearchOptions& options, double shift_m);

/// The median length (px) of the flow (CV_32F planes) at `pixels`; +infinity with none.
double MedianFlowLength(const cv::Mat& flow_x_px, const cv::Mat& flow_y_px,
                        const std::vector<cv::Point>& pixels);

/// The index of the lowest score after a moving average over +-half_window neighbours (the
/// window cut at the ends; non-finite scores left out of it), of equal ones the nearest to
/// `preferred`. -1 when no score is finite.
int SmoothedArgmin(const std::vector<double>& scores, int half_window, int preferred);

}  // namespace lhmap::pipeline
