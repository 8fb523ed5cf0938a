// The paper's evaluation protocol on a KITTI-format sequence (`lhmap evaluate`;
// docs/localizer.md): seeded perturbations, every mode on the map (and hybrid on the full map),
// statistics, report files.
#pragma once

#include <string>
#include <vector>

#include "lhmap/core/pose_network.h"
#include "lhmap/pipeline/frames.h"
#include "lhmap/pipeline/localizer.h"
#include "lhmap/pipeline/statistics.h"

namespace lhmap::pipeline {

/// YAML section `eval` (docs/localizer.md).
struct EvalOptions {
  std::string dataset = "data/kitti";
  std::string sequence = "00";
  std::string poses;     // ground truth: a KITTI poses file ("": the dataset's poses/XX.txt)
  std::string map;       // .lhmap or .pcd
  std::string full_map;  // optional: also hybrid on this map (the "no loss" check)
  std::string edge_map;  // optional: the edge alignment's points on `map` (an edge layer)
  int first_frame = 0, frame_count = -1, frame_step = 1;
  int full_map_frame_step = 4;  // every k-th evaluated frame for the full-map comparison
  uint64_t seed = 1;
  double max_t_m = 2.0;  // the protocol's iteration-1 range
  double max_r_deg = 10.0;
  std::string perturbations;  // reuse this file instead of drawing (--perturbations)
  std::vector<LocalizerMode> modes = {LocalizerMode::kHybrid, LocalizerMode::kMlp};
  int overlays = 3;                 // frames with GT / initial / estimate overlays
  std::string report = "markdown";  // markdown | html
  std::string out_dir = "out/eval";
  bool grey_images = false;  // ablation: uniform grey camera images (does the network use them?)

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("dataset", dataset);
    v("sequence", sequence);
    v("poses", poses);
    v("map", map);
    v("full_map", full_map);
    v("edge_map", edge_map);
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

/// One evaluated configuration (a mode on a map).
struct EvalRun {
  std::string name;  // e.g. "hybrid", "mlp", "hybrid (full map)"
  LocalizerMode mode = LocalizerMode::kHybrid;
  std::string map_path;
  size_t map_points = 0;
  std::vector<PassStats> passes;  // [0] the initial poses, then one per pass
  /// With edge alignment: the last pass before it (its solve's pose), and the share of frames it
  /// moved (edge_alignment.* guards keep the others).
  bool has_edge_alignment = false;
  PassStats before_edge_alignment;
  double edge_aligned_rate = 0;
  Quantiles edge_alignment_ms;  // per frame where it ran (in solver_ms)
  /// With the ground step (ground.enabled): the share of frames whose final estimate it snapped
  /// to a road plane (the others had none below them).
  bool has_ground = false;
  double ground_snapped_rate = 0;
  Quantiles preprocess_ms, network_ms, solver_ms, total_ms;  // per frame, all passes
  double success_rate = 0;
  std::vector<std::pair<LocalizationStatus, int>> not_flagged;  // NotFlaggedByStatus
  CovarianceConsistency covariance;                             // of the frames flagged successful
  std::vector<FrameRun> frames;
};

struct EvalReport {
  std::vector<EvalRun> runs;
  std::string report_path, json_path, perturbations_path;
  // Where the perturbations came from: the file eval.perturbations named, or the seeded draw.
  std::string perturbations_source;
  std::string table_markdown, timing_markdown;  // what the report shows
  std::string axes_markdown;                    // initial and last pass, per axis
  std::string covariance_markdown;  // the covariances' consistency, per run (statistics.h)
  // Below the timing table, per run: edge alignment's time and share of frames moved, the ground
  // step's share of frames snapped, and why the frames not flagged successful were not ("" with
  // none of these).
  std::string stage_notes;
};

/// The whole protocol: perturbation file (drawn and written, or read), every mode on the map (and
/// hybrid on the full map when given), statistics, report (Markdown/HTML with the table, CDF plots
/// and overlays), JSON, per-frame CSVs (errors, covariances) and KITTI poses, all under
/// eval.out_dir.
EvalReport Evaluate(const EvalOptions& eval, const LocalizerOptions& localizer,
                    const PoseNetworkSource& networks, bool progress);

}  // namespace lhmap::pipeline
