#include "figures.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "format.h"
#include "lhmap/core/image_io.h"

namespace lhmap::pipeline {

void WriteCdfPlot(const std::string& path, const std::string& title, const std::string& unit,
                  const std::vector<std::string>& names,
                  const std::vector<std::vector<double>>& errors, double x_max) {
  const int w = 720, h = 420, left = 60, right = 20, top = 40, bottom = 50;
  cv::Mat plot(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const int pw = w - left - right, ph = h - top - bottom;
  auto to_px = [&](double x, double y) {
    return cv::Point(left + static_cast<int>(pw * std::min(x, x_max) / x_max),
                     top + static_cast<int>(ph * (1.0 - y)));
  };
  for (int k = 0; k <= 4; ++k) {  // grid and tick labels
    const double fx = k / 4.0;
    cv::line(plot, to_px(fx * x_max, 0), to_px(fx * x_max, 1), {225, 225, 225}, 1);
    cv::line(plot, to_px(0, fx), to_px(x_max, fx), {225, 225, 225}, 1);
    cv::putText(plot, Format("%.2f", fx * x_max), to_px(fx * x_max, 0) + cv::Point(-14, 18),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1);
    cv::putText(plot, Format("%.2f", fx), to_px(0, fx) + cv::Point(-40, 4),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1);
  }
  cv::rectangle(plot, to_px(0, 1), to_px(x_max, 0), {0, 0, 0}, 1);
  const cv::Scalar colours[] = {{200, 80, 20},  {30, 30, 200}, {40, 160, 40},
                                {150, 50, 150}, {0, 140, 220}, {90, 90, 90}};
  for (size_t r = 0; r < errors.size(); ++r) {
    std::vector<double> e = errors[r];
    std::sort(e.begin(), e.end());
    const cv::Scalar& c = colours[r % 6];
    cv::Point prev = to_px(0, 0);
    for (size_t i = 0; i < e.size(); ++i) {
      const cv::Point p = to_px(e[i], (i + 1.0) / e.size());
      cv::line(plot, prev, cv::Point(p.x, prev.y), c, 2);
      cv::line(plot, cv::Point(p.x, prev.y), p, c, 2);
      prev = p;
    }
    cv::line(plot, prev, cv::Point(to_px(x_max, 0).x, prev.y), c, 2);
    cv::putText(plot, names[r], {left + 10, top + 20 + 18 * static_cast<int>(r)},
                cv::FONT_HERSHEY_SIMPLEX, 0.5, c, 1);
  }
  cv::putText(plot, title, {left, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1);
  cv::putText(plot, "error (" + unit + ")", {left + pw / 2 - 40, h - 12}, cv::FONT_HERSHEY_SIMPLEX,
              0.45, {0, 0, 0}, 1);
  WritePng(path, plot);
}

cv::Mat OverlayPanels(const KittiSequence& sequence, const MapIndex& index, size_t frame,
                      const CropOptions& crop, const ProjectionOptions& projection,
                      const std::vector<Rigid3d>& poses, const std::vector<std::string>& labels) {
  const cv::Mat image = sequence.ReadImage(frame);
  const Rigid3d cam_from_velo = sequence.calibration().Cam2FromVelo();
  std::vector<cv::Mat> panels;
  std::vector<Eigen::Vector3f> points;
  for (size_t k = 0; k < poses.size(); ++k) {
    index.Crop(cam_from_velo.Inverse() * poses[k], cam_from_velo, crop, &points, nullptr);
    cv::Mat panel =
        DrawDepthOverlay(image, ProjectPoints(points, sequence.camera2(), projection), 60.0);
    cv::putText(panel, labels[k], {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, {0, 0, 0}, 4);
    cv::putText(panel, labels[k], {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, {255, 255, 255}, 2);
    panels.push_back(panel);
  }
  cv::Mat out;
  cv::vconcat(panels, out);
  return out;
}

}  // namespace lhmap::pipeline
