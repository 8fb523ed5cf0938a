#include "lhmap/pipeline/evaluate.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "figures.h"
#include "format.h"
#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/pipeline/report.h"

namespace lhmap::pipeline {
namespace {

std::string SafeName(std::string name) {
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  while (!name.empty() && name.back() == '_') name.pop_back();
  return name;
}

// The perturbations: drawn and written, or read; always used as read back from the file, so a
// rerun with --perturbations reproduces every number.
std::vector<FramePerturbation> PreparePerturbations(const EvalOptions& eval,
                                                    const KittiSequence& sequence,
                                                    const std::string& path) {
  std::vector<FramePerturbation> perturbations;
  if (eval.perturbations.empty()) {
    const std::vector<size_t> frames =
        SelectFrames(sequence.size(), eval.first_frame, eval.frame_count, eval.frame_step);
    WritePerturbations(path, SamplePerturbations(frames, eval.seed, eval.max_t_m, eval.max_r_deg),
                       "lhmap evaluate: sequence " + eval.sequence + ", seed " +
                           std::to_string(eval.seed) + ", uniform +-" + Format("%g", eval.max_t_m) +
                           " m, +-" + Format("%g", eval.max_r_deg) +
                           " deg per axis (docs/conventions.md)\n"
                           "init_cam_from_map = delta * gt_cam_from_map");
    perturbations = ReadPerturbations(path);
  } else {
    // The file's rows, selected by position with the same keys (all of them by default).
    const std::vector<FramePerturbation> rows = ReadPerturbations(eval.perturbations);
    if (rows.empty())
      throw FileError(eval.perturbations + ": the perturbation file lists no frames");
    for (size_t k :
         SelectFrames(rows.size(), eval.first_frame, eval.frame_count, eval.frame_step)) {
      perturbations.push_back(rows[k]);
    }
    if (std::filesystem::absolute(eval.perturbations) != std::filesystem::absolute(path)) {
      WritePerturbations(path, perturbations, "lhmap evaluate: copied from " + eval.perturbations);
    }
  }
  return perturbations;  // never empty: SelectFrames throws on an empty selection
}

// Statistics of a run from its frames: errors per pass, stage-time quantiles, success rate, the
// edge alignment's share and time, the ground step's share, the statuses of the frames not flagged
// successful and the covariances' consistency.
void Summarize(int passes, EvalRun* run) {
  run->passes.clear();
  for (int pass = 0; pass <= passes; ++pass) {
    run->passes.push_back(ComputePassStats(run->frames, pass));
  }
  run->preprocess_ms = TimeQuantiles(run->frames, &StageTimes::preprocess_s);
  run->network_ms = TimeQuantiles(run->frames, &StageTimes::network_s);
  run->solver_ms = TimeQuantiles(run->frames, &StageTimes::solver_s);
  run->total_ms = TimeQuantiles(run->frames, nullptr);
  run->success_rate = std::count_if(run->frames.begin(), run->frames.end(),
                                    [](const FrameRun& f) { return f.result.success; }) /
                      static_cast<double>(run->frames.size());
  int aligned = 0;
  std::vector<double> edge_ms;
  for (const FrameRun& f : run->frames) {
    if (f.result.passes.empty() || !f.result.passes.back().edge_alignment_ran) continue;
    edge_ms.push_back(1000.0 * f.result.passes.back().edge_alignment_s);
    aligned += f.result.passes.back().edge_aligned;
  }
  run->has_edge_alignment = !edge_ms.empty();
  run->edge_alignment_ms = {Quantile(edge_ms, 0.5), Quantile(edge_ms, 0.95)};
  run->before_edge_alignment = ComputePassStats(run->frames, passes, true);
  run->edge_aligned_rate = aligned / static_cast<double>(run->frames.size());
  int ground_ran = 0, snapped = 0;
  for (const FrameRun& f : run->frames) {
    if (f.result.passes.empty() || !f.result.passes.back().ground_ran) continue;
    ++ground_ran;
    snapped += f.result.passes.back().ground_snapped;
  }
  run->has_ground = ground_ran > 0;
  run->ground_snapped_rate = snapped / static_cast<double>(run->frames.size());
  run->not_flagged = NotFlaggedByStatus(run->frames);
  run->covariance = ComputeCovarianceConsistency(run->frames);
}

// One mode on one map over the perturbations' frames.
EvalRun RunMode(const std::string& name, LocalizerMode mode, const std::string& map_path,
                const PointMap& points, const PointMap* edge_map,
                const std::vector<FramePerturbation>& list, const EvalOptions& eval,
                const LocalizerOptions& localizer, const PoseNetworkSource& networks,
                const KittiSequence& sequence, bool progress) {
  EvalRun run;
  run.name = name;
  run.mode = mode;
  run.map_path = map_path;
  LocalizerOptions o = localizer;
  o.mode = mode;
  Localizer loc(o, networks, points, sequence.calibration().Cam2FromVelo());
  if (edge_map != nullptr) loc.SetEdgeMap(*edge_map);
  run.map_points = loc.map_size();
  run.frames = LocalizeFrames(loc, sequence, list, name, progress, eval.grey_images);
  Summarize(localizer.passes, &run);
  return run;
}

// The first run restricted to every full_map_frame_step-th frame: the full map's comparison.
EvalRun SameFramesRun(const EvalRun& first, int step, int passes) {
  EvalRun same;
  same.name = EnumToString(first.mode) + " (LHMap, same frames)";
  same.mode = first.mode;
  same.map_path = first.map_path;
  same.map_points = first.map_points;
  for (size_t i = 0; i < first.frames.size(); i += step) same.frames.push_back(first.frames[i]);
  Summarize(passes, &same);
  return same;
}

// Per-run files: the errors and covariances CSVs and the estimated poses.
void WriteRunFiles(const std::string& out_dir, const KittiSequence& sequence,
                   const std::vector<EvalRun>& runs) {
  for (const EvalRun& run : runs) {
    const std::string stem = out_dir + "/" + SafeName(run.name);
    WriteErrorsCsv(stem + "_errors.csv", run.frames);
    WriteCovariancesCsv(stem + "_covariances.csv", run.frames);
    WriteEstimatedPoses(stem + "_poses.txt", sequence, run.frames);
  }
}

// CDF plots: initial poses and every run's final pass.
void WriteCdfPlots(const std::string& out_dir, int passes, const std::vector<EvalRun>& runs) {
  std::vector<std::string> names = {"initial"};
  std::vector<std::vector<double>> t_err(1), r_err(1);
  for (const FrameRun& f : runs.front().frames) {
    const PoseError e = ComputePoseError(f.init_cam_from_map, f.gt_cam_from_map);
    t_err[0].push_back(e.translation_m);
    r_err[0].push_back(e.rotation_deg);
  }
  for (const EvalRun& run : runs) {
    names.push_back(run.name + ", pass " + std::to_string(passes));
    t_err.emplace_back();
    r_err.emplace_back();
    for (const FrameRun& f : run.frames) {
      const PoseError e = ComputePoseError(f.result.cam_from_map, f.gt_cam_from_map);
      t_err.back().push_back(e.translation_m);
      r_err.back().push_back(e.rotation_deg);
    }
  }
  const PassStats& last = runs.front().passes.back();
  WriteCdfPlot(out_dir + "/cdf_translation.png", "Translation error CDF", "m", names, t_err,
               std::max(0.5, 2.0 * last.median_t_m + 0.2));
  WriteCdfPlot(out_dir + "/cdf_rotation.png", "Rotation error CDF", "deg", names, r_err,
               std::max(1.0, 2.0 * last.median_r_deg + 0.5));
}

// Overlays of the first run on evenly spread frames; returns the files' names.
std::vector<std::string> WriteOverlays(const EvalOptions& eval, const LocalizerOptions& localizer,
                                       const KittiSequence& sequence, const PointMap& map,
                                       const EvalRun& run) {
  std::vector<std::string> files;
  const MapIndex index(map);
  const int n = std::min<int>(eval.overlays, static_cast<int>(run.frames.size()));
  for (int k = 0; k < n; ++k) {
    const FrameRun& f = run.frames[k * run.frames.size() / n];
    const PoseError e0 = ComputePoseError(f.init_cam_from_map, f.gt_cam_from_map);
    const PoseError e1 = ComputePoseError(f.result.cam_from_map, f.gt_cam_from_map);
    char name[64];
    std::snprintf(name, sizeof(name), "overlay_%06zu.png", f.frame);
    WritePng(eval.out_dir + "/" + name,
             OverlayPanels(sequence, index, f.frame, localizer.crop, localizer.projection,
                           {f.gt_cam_from_map, f.init_cam_from_map, f.result.cam_from_map},
                           {"ground truth",
                            "initial: " + Format("%.2f m", e0.translation_m) +
                                Format(", %.2f deg", e0.rotation_deg),
                            run.name + ": " + Format("%.3f m", e1.translation_m) +
                                Format(", %.2f deg", e1.rotation_deg)}));
    files.push_back(name);
  }
  return files;
}

std::string ReportIntro(const EvalOptions& eval, const EvalReport& report, size_t frames,
                        int passes) {
  return "Sequence " + eval.sequence + " of " + eval.dataset + ", " + std::to_string(frames) +
         " frames, initial poses from " + report.perturbations_path + " (" +
         report.perturbations_source + "). Map: " + eval.map + " (" +
         std::to_string(report.runs.front().map_points) + " points, " +
         std::to_string(report.runs.front().map_points * 16) +
         " bytes as float32 x y z intensity)" +
         (eval.edge_map.empty() ? std::string()
                                : "; the edge alignment's points from " + eval.edge_map) +
         ". Failure: translation error above 4 m (CMRNet++) or "
         "3 m (the paper). Times per frame, all " +
         std::to_string(passes) + " passes, median / p95." +
         (eval.grey_images
              ? " Ablation: every camera image replaced by uniform grey (eval.grey_images)."
              : "");
}

}  // namespace

void EvalOptions::Check() const {
  if (dataset.empty()) throw std::invalid_argument("eval.dataset must name a KITTI dataset root");
  if (map.empty()) throw std::invalid_argument("eval.map must name an .lhmap or .pcd file");
  CheckInRange("eval.first_frame", first_frame, 0, 1000000000);
  CheckInRange("eval.frame_step", frame_step, 1, 1000000);
  CheckInRange("eval.full_map_frame_step", full_map_frame_step, 1, 1000000);
  if (frame_count == 0 || frame_count < -1) {
    throw std::invalid_argument("eval.frame_count must be -1 (all) or positive");
  }
  CheckInRange("eval.max_t_m", max_t_m, 0.0, 20.0);
  CheckInRange("eval.max_r_deg", max_r_deg, 0.0, 90.0);
  if (modes.empty()) throw std::invalid_argument("eval.modes must list at least one mode");
  CheckInRange("eval.overlays", overlays, 0, 100);
  if (report != "markdown" && report != "html") {
    throw std::invalid_argument("eval.report must be markdown or html, got '" + report + "'");
  }
  if (out_dir.empty()) throw std::invalid_argument("eval.out_dir must not be empty");
}

EvalReport Evaluate(const EvalOptions& eval, const LocalizerOptions& localizer,
                    const PoseNetworkSource& networks, bool progress) {
  eval.Check();
  localizer.Check();
  const KittiSequence sequence(eval.dataset, eval.sequence, eval.poses);
  if (!sequence.has_poses()) {
    throw std::invalid_argument("sequence " + eval.sequence + " of " + eval.dataset +
                                " has no ground-truth poses: it cannot be evaluated");
  }
  std::filesystem::create_directories(eval.out_dir);
  EvalReport report;
  report.perturbations_path = eval.out_dir + "/perturbations.csv";
  report.perturbations_source = eval.perturbations.empty()
                                    ? "drawn with seed " + std::to_string(eval.seed) +
                                          ", uniform +-" + Format("%g", eval.max_t_m) + " m, +-" +
                                          Format("%g", eval.max_r_deg) + " deg"
                                    : "read from " + eval.perturbations;
  const std::vector<FramePerturbation> perturbations =
      PreparePerturbations(eval, sequence, report.perturbations_path);

  // Every mode on the map (read once; every run's Localizer gets its own copy).
  // The edge layer, when given, serves the edge alignment on that map (not on the full map).
  const PointMap map = ReadLocalizationMap(eval.map);
  const PointMap edge_map = eval.edge_map.empty() ? PointMap() : ReadEdgeLayer(eval.edge_map);
  const PointMap* edges = eval.edge_map.empty() ? nullptr : &edge_map;
  for (const LocalizerMode mode : eval.modes) {
    report.runs.push_back(RunMode(EnumToString(mode), mode, eval.map, map, edges, perturbations,
                                  eval, localizer, networks, sequence, progress));
  }
  // Hybrid on the full map every full_map_frame_step-th frame, and the first run on the same ones.
  if (!eval.full_map.empty()) {
    std::vector<FramePerturbation> subset;
    for (size_t i = 0; i < perturbations.size(); i += eval.full_map_frame_step) {
      subset.push_back(perturbations[i]);
    }
    report.runs.push_back(RunMode("hybrid (full map)", LocalizerMode::kHybrid, eval.full_map,
                                  ReadLocalizationMap(eval.full_map), nullptr, subset, eval,
                                  localizer, networks, sequence, progress));
    report.runs.push_back(
        SameFramesRun(report.runs.front(), eval.full_map_frame_step, localizer.passes));
  }

  // The files: per run, figures, tables, report and JSON.
  WriteRunFiles(eval.out_dir, sequence, report.runs);
  WriteCdfPlots(eval.out_dir, localizer.passes, report.runs);
  ReportContext context;
  context.overlay_files = WriteOverlays(eval, localizer, sequence, map, report.runs.front());
  context.intro = ReportIntro(eval, report, perturbations.size(), localizer.passes);
  context.sequence = eval.sequence;
  context.dataset = eval.dataset;
  context.frames = perturbations.size();
  context.passes = localizer.passes;
  RenderTables(&report);
  WriteReport(eval.out_dir, eval.report, context, &report);
  WriteJsonReport(eval.out_dir, context, &report);
  return report;
}

}  // namespace lhmap::pipeline
