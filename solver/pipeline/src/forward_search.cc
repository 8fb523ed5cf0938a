#include "lhmap/pipeline/forward_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "lhmap/core/config.h"

namespace lhmap::pipeline {

void ForwardSearchOptions::Check() const {
  if (before_pass != 0) CheckInRange("forward_search.before_pass", before_pass, 1, 10);
  CheckInRange("forward_search.range_m", range_m, 0.0, 100.0);
  CheckInRange("forward_search.step_m", step_m, 0.01, 100.0);
  CheckInRange("forward_search.smoothing", smoothing, 0, 100);
  if (range_m / step_m > 1000.0) {
    throw std::invalid_argument("forward_search: range_m / step_m must be at most 1000, got " +
                                std::to_string(range_m / step_m));
  }
}

std::vector<double> ForwardSearchOffsets(const ForwardSearchOptions& options) {
  const int half = static_cast<int>(std::floor(options.range_m / options.step_m + 1e-9));
  std::vector<double> offsets;
  for (int k = -half; k <= half; ++k) offsets.push_back(k * options.step_m);
  return offsets;
}

bool AtEndOfScan(const ForwardSearchOptions& options, double shift_m) {
  const std::vector<double> offsets = ForwardSearchOffsets(options);
  return offsets.size() > 1 && (shift_m == offsets.front() || shift_m == offsets.back());
}

double MedianFlowLength(const cv::Mat& flow_x_px, const cv::Mat& flow_y_px,
                        const std::vector<cv::Point>& pixels) {
  if (pixels.empty()) return std::numeric_limits<double>::infinity();
  std::vector<float> lengths;
  lengths.reserve(pixels.size());
  for (const cv::Point& p : pixels) {
    lengths.push_back(std::hypot(flow_x_px.at<float>(p), flow_y_px.at<float>(p)));
  }
  const auto middle = lengths.begin() + lengths.size() / 2;
  std::nth_element(lengths.begin(), middle, lengths.end());
  return *middle;
}

int SmoothedArgmin(const std::vector<double>& scores, int half_window, int preferred) {
  const int n = static_cast<int>(scores.size());
  int best = -1;
  double best_score = std::numeric_limits<double>::infinity();
  for (int j = 0; j < n; ++j) {
    if (!std::isfinite(scores[j])) continue;
    double sum = 0.0;
    int count = 0;
    for (int i = std::max(0, j - half_window); i <= std::min(n - 1, j + half_window); ++i) {
      if (!std::isfinite(scores[i])) continue;
      sum += scores[i];
      ++count;
    }
    const double score = sum / count;
    if (score < best_score ||
        (score == best_score && std::abs(j - preferred) < std::abs(best - preferred))) {
      best_score = score;
      best = j;
    }
  }
  return best;
}

}  // namespace lhmap::pipeline
