// The evaluation's figures (private to lhmap::pipeline): error CDF plots and overlays of the map
// projected at a frame's poses.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"

namespace lhmap::pipeline {

/// Empirical CDFs of one error, one curve per run (names[k] for errors[k]), as a PNG with the
/// x axis from 0 to x_max.
void WriteCdfPlot(const std::string& path, const std::string& title, const std::string& unit,
                  const std::vector<std::string>& names,
                  const std::vector<std::vector<double>>& errors, double x_max);

/// The map projected into the frame's image at each of `poses` (cam_from_map), one labelled
/// panel each, stacked.
cv::Mat OverlayPanels(const KittiSequence& sequence, const MapIndex& index, size_t frame,
                      const CropOptions& crop, const ProjectionOptions& projection,
                      const std::vector<Rigid3d>& poses, const std::vector<std::string>& labels);

}  // namespace lhmap::pipeline
