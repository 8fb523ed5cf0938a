// Edge alignment (docs/solver.md, "Edge alignment"): the map points that lie on a LiDAR
// reflectance edge (a lane marking's border, a change of material) should project onto an edge
// of the camera image. Ceres moves cam_from_map so that they land on the image's edge distance
// field, from coarse to fine, with the start pose as a prior. The localizer runs it after its
// last pass (docs/localizer.md).
#pragma once

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/solver/costs.h"
#include "lhmap/solver/pose_manifold.h"

namespace lhmap {

/// YAML section `edge_alignment`.
struct EdgeAlignOptions {
  bool enabled = true;
  // The image's edges: Canny on the grey image after a Gaussian blur, then the distance to the
  // nearest edge pixel, capped at truncate_px.
  double pre_blur_sigma_px = 1.0;
  double canny_low = 15.0;  // docs/training.md, "Edge alignment"
  double canny_high = 45.0;
  double truncate_px = 5.0;
  /// One solve per entry, coarse to fine: the distance field blurred with this sigma (pixels; 0:
  /// unblurred). The edge points are selected again at the start of each.
  std::vector<double> blur_sigmas_px = {1.0};
  // The map's edge points, among the points visible at the current pose (the nearest within
  // occlusion_window_px, by depth_tolerance): the midpoint of each visible point and its nearest
  // visible partner on the same surface (depths within depth_tolerance) whose LiDAR intensity is
  // more than intensity_step higher, searched up to pair_reach_u_px across and pair_reach_v_px
  // along the image's columns (a scan line's returns lie ~2.4 px apart in KITTI's image, its
  // beams ~5 px).
  double intensity_step = 0.15;
  int pair_reach_u_px = 3;
  int pair_reach_v_px = 6;
  int occlusion_window_px = 7;
  double depth_tolerance = 0.05;  // relative, plus 0.1 m
  double min_depth_m = 0.5;
  double max_depth_m = 60.0;
  /// The map's occluding contours as edge points too: where the visible map's depth (the z-buffer
  /// opened over occlusion_window_px, which fills the gaps between a surface's points) jumps
  /// between neighbouring pixels by more than depth_step times the nearer depth plus
  /// depth_step_min_m, both sides seen, one point on the nearer side's depth through the midpoint
  /// of the two pixels, every contour_stride_px-th along the contour's rows and columns. An edge
  /// between an object and what lies behind it shows in the image whatever the two surfaces'
  /// reflectances are.
  bool depth_edges = false;
  bool reflectance_edges = true;
  double depth_step = 0.3;
  double depth_step_min_m = 0.5;
  int contour_stride_px = 2;
  // The solve: residual = distance / pixel_sigma_px under a Cauchy loss of scale loss_scale_px,
  // and the start pose as a prior with these standard deviations per axis.
  double pixel_sigma_px = 5.0;
  double loss_scale_px = 2.0;
  double prior_sigma_t_m = 0.3;
  double prior_sigma_r_deg = 1.0;
  /// With a start covariance given: the prior takes its shape (the directions the start is sure
  /// of), scaled so that its translation block's trace is 3 prior_sigma_t_m^2.
  bool prior_from_covariance = true;
  int max_iterations = 15;  // per solve
  int min_points = 100;     // fewer edge points: no alignment (the start is kept)
  int max_points = 2000;    // more: every k-th is kept (0: all)
  /// An alignment that moves the pose further than this from its start is rejected (the start is
  /// kept).
  double max_step_m = 1.0;
  double max_step_deg = 3.0;
  /// The gate: the evidence of the image's edges for the aligned pose is its contrast, one minus
  /// the edge points' mean capped distance there (on the last solve's field) over their mean
  /// distance with the image shifted by contrast_shift_px left, right, up and down (the pose turned
  /// by that many pixels' angle). An alignment whose contrast is below min_contrast keeps the start
  /// (0: no gate): where the edges do not single out a pose, the start is the better guess.
  double min_contrast = 0.1;  // docs/training.md, "Edge alignment"
  double contrast_shift_px = 3.0;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("enabled", enabled);
    v("pre_blur_sigma_px", pre_blur_sigma_px);
    v("canny_low", canny_low);
    v("canny_high", canny_high);
    v("truncate_px", truncate_px);
    v("blur_sigmas_px", blur_sigmas_px);
    v("intensity_step", intensity_step);
    v("pair_reach_u_px", pair_reach_u_px);
    v("pair_reach_v_px", pair_reach_v_px);
    v("occlusion_window_px", occlusion_window_px);
    v("depth_tolerance", depth_tolerance);
    v("min_depth_m", min_depth_m);
    v("max_depth_m", max_depth_m);
    v("depth_edges", depth_edges);
    v("reflectance_edges", reflectance_edges);
    v("depth_step", depth_step);
    v("depth_step_min_m", depth_step_min_m);
    v("contour_stride_px", contour_stride_px);
    v("pixel_sigma_px", pixel_sigma_px);
    v("loss_scale_px", loss_scale_px);
    v("prior_sigma_t_m", prior_sigma_t_m);
    v("prior_sigma_r_deg", prior_sigma_r_deg);
    v("prior_from_covariance", prior_from_covariance);
    v("max_iterations", max_iterations);
    v("min_points", min_points);
    v("max_points", max_points);
    v("max_step_m", max_step_m);
    v("max_step_deg", max_step_deg);
    v("min_contrast", min_contrast);
    v("contrast_shift_px", contrast_shift_px);
  }
  void Check() const;
};

/// The image's edge distance field (CV_32F, pixels, capped at truncate_px, not blurred) of an
/// 8-bit grey image.
cv::Mat EdgeDistanceField(const EdgeAlignOptions& options, const cv::Mat& grey);

/// The map's edge points visible at cam_from_map (map frame): with reflectance_edges, midpoints of
/// neighbour pairs across an intensity step (EdgeAlignOptions), which lie on the edge itself where
/// either point of the pair lies up to a LiDAR step beside it; with depth_edges, points on the
/// occluding contours (after the reflectance points). Keeps its full-image buffers per thread
/// between calls (about 11 MB at KITTI's size).
std::vector<Eigen::Vector3d> SelectEdgePoints(const EdgeAlignOptions& options,
                                              const PinholeCamera& camera,
                                              const std::vector<Eigen::Vector3f>& points_in_map,
                                              const std::vector<float>& intensity,
                                              const Rigid3d& cam_from_map);

struct EdgeAlignSummary {
  bool aligned = false;                 // false: the start was kept (reason says why)
  int num_points = 0;                   // edge points of the last solve
  double start_mean_distance_px = 0.0;  // over those points, the last solve's field, capped
  double final_mean_distance_px = 0.0;
  double contrast = 0.0;                // at the aligned pose (EdgeAlignOptions::min_contrast)
  double step_m = 0.0, step_deg = 0.0;  // from the start
  double time_s = 0.0;
  std::string reason;
};

/// What the alignment needs of the image alone: its edge distance field and that field blurred
/// with each of options.blur_sigmas_px (continuous CV_32F). It depends on no pose: a caller can
/// prepare it once for several starts on one image, or on a thread of its own (the localizer
/// does not: beside LibTorch's threads on 2 cores that slowed the network by far more than it
/// saved; docs/development.md, "Where a frame's time goes").
struct ImageEdges {
  cv::Mat field;
  std::vector<cv::Mat> blurred;  // one per blur sigma
};

/// The ImageEdges of an 8-bit grey image (std::invalid_argument for another type).
ImageEdges PrepareImageEdges(const EdgeAlignOptions& options, const cv::Mat& grey);

/// Aligns cam_from_map (in: the start, out: the result; unchanged unless `aligned`) to the edges
/// of `grey` (CV_8UC1 of the camera's size; std::invalid_argument otherwise, and for invalid
/// options). `intensity` holds one value per point. `start_covariance` (may be null; tangent
/// convention) shapes the prior with options.prior_from_covariance.
EdgeAlignSummary AlignToImageEdges(const EdgeAlignOptions& options, const PinholeCamera& camera,
                                   const cv::Mat& grey,
                                   const std::vector<Eigen::Vector3f>& points_in_map,
                                   const std::vector<float>& intensity, Rigid3d* cam_from_map,
                                   const Matrix6d* start_covariance = nullptr);

/// The same with the image's edges prepared before (PrepareImageEdges with the same options; their
/// field must have the camera's size and one blurred field per blur sigma, std::invalid_argument
/// otherwise). Its time_s leaves out their preparation.
EdgeAlignSummary AlignToImageEdges(const EdgeAlignOptions& options, const PinholeCamera& camera,
                                   const ImageEdges& edges,
                                   const std::vector<Eigen::Vector3f>& points_in_map,
                                   const std::vector<float>& intensity, Rigid3d* cam_from_map,
                                   const Matrix6d* start_covariance = nullptr);

}  // namespace lhmap
