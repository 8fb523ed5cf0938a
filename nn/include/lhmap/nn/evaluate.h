// Localizing KITTI-format frames and evaluating them with the paper's protocol (`lhmap localize`,
// `lhmap evaluate`; docs/localizer.md).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/nn/localizer.h"

namespace lhmap::nn {

/// The map the localizer projects: an LHMap file (.lhmap) or a PCD (a full voxel map or the
/// LHMap's PCD). Throws FileError naming the file.
PointMap ReadLocalizationMap(const std::string& path);

/// Frames first, first + step, ... (count of them, or to the end for count < 0) of a sequence of
/// `size` frames; throws std::invalid_argument for an empty selection.
std::vector<size_t> SelectFrames(size_t size, int first, int count, int step);

/// One localized frame.
struct FrameRun {
  size_t frame = 0;
  Rigid3d gt_cam_from_map, init_cam_from_map;
  LocalizationResult result;
};

/// Localizes every frame of `perturbations` from delta * ground truth (the sequence needs poses).
/// Progress on stderr when asked. Frames outside the sequence throw std::out_of_range naming them.
/// With `grey_images` every camera image is replaced by a uniform grey one (128) of the same size:
/// what is left is what the localizer gets from the map and the prior alone.
std::vector<FrameRun> LocalizeFrames(Localizer& localizer, const KittiSequence& sequence,
                                     const std::vector<FramePerturbation>& perturbations,
                                     const std::string& label, bool progress,
                                     bool grey_images = false);

/// Writes estimated poses (map_from_cam0, KITTI poses format, one line per run) atomically.
void WriteEstimatedPoses(const std::string& path, const KittiSequence& sequence,
                         const std::vector<FrameRun>& runs);
/// Per frame and pass: frame,pass,translation_error_m,rotation_error_deg,success,reason (pass 0 is
/// the initial pose). Written atomically.
void WriteErrorsCsv(const std::string& path, const std::vector<FrameRun>& runs);

/// YAML section `eval` (docs/localizer.md).
struct EvalOptions {
  std::string dataset = "data/kitti";
  std::string sequence = "00";
  std::string map;       // .lhmap or .pcd
  std::string full_map;  // optional: also hybrid on this map (the "no loss" check)
  int first_frame = 0, frame_count = -1, frame_step = 1;
  int full_map_frame_step = 4;  // every k-th evaluated frame for the full-map comparison
  uint64_t seed = 1;
  double max_t_m = 2.0;  // the protocol's iteration-1 range
  double max_r_deg = 10.0;
  std::string perturbations;  // reuse this file instead of drawing (--perturbations)
  std::vector<std::string> modes = {"hybrid", "mlp"};
  int overlays = 3;                 // frames with GT / initial / estimate overlays
  std::string report = "markdown";  // markdown | html
  std::string out_dir = "out/eval";
  bool grey_images = false;  // ablation: uniform grey camera images (does the network use them?)

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("dataset", dataset);
    v("sequence", sequence);
    v("map", map);
    v("full_map", full_map);
    v("first_frame", first_frame);
    v("frame_count", frame_count);
    v("frame_step", frame_step);
    v("full_map_frame_step", full_map_frame_step);
    v("seed", seed);
    v("max_t_m", max_t_m);
    v("max_r_deg", max_r_deg);
    v("perturbations", perturbations);
    v("modes", modes);
    v("overlays", overlays);
    v("report", report);
    v("out_dir", out_dir);
    v("grey_images", grey_images);
  }
  void Check() const;
};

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
/// One evaluated configuration (a mode on a map).
struct EvalRun {
  std::string name;  // e.g. "hybrid", "mlp", "hybrid (full map)"
  std::string mode;
  std::string map_path;
  size_t map_points = 0;
  std::vector<PassStats> passes;  // [0] the initial poses, then one per pass
  /// With edge alignment: the last pass before it (its solve's pose), and the share of frames it
  /// moved (edge_alignment.* guards keep the others).
  bool has_edge_alignment = false;
  PassStats before_edge_alignment;
  double edge_aligned_rate = 0;
  Quantiles edge_alignment_ms;  // per frame where it ran (in solver_ms)
  Quantiles preprocess_ms, network_ms, solver_ms, total_ms;  // per frame, all passes
  double success_rate = 0;
  std::vector<FrameRun> frames;
};
struct EvalReport {
  std::vector<EvalRun> runs;
  std::string report_path, json_path, perturbations_path;
  std::string table_markdown, timing_markdown;  // what the report shows
  std::string axes_markdown;                    // initial and last pass, per axis
  std::string edge_note;  // edge alignment's time and share of frames moved, per run ("" without)
};

/// The whole protocol: perturbation file (drawn and written, or read), every mode on the map (and
/// hybrid on the full map when given), statistics, report (Markdown/HTML with the table, CDF plots
/// and overlays), JSON, per-frame CSVs and KITTI poses, all under eval.out_dir.
EvalReport Evaluate(const EvalOptions& eval, const LocalizerOptions& localizer,
                    const PoseNetOptions& network, const TorchRuntimeOptions& runtime,
                    bool progress);

/// Statistics of pass `pass` (0: initial) over `frames`; `before_edge_alignment`: the last pass's
/// pose before its edge alignment where one ran.
PassStats ComputePassStats(const std::vector<FrameRun>& frames, int pass,
                           bool before_edge_alignment = false);

}  // namespace lhmap::nn
