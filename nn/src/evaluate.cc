#include "lhmap/nn/evaluate.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/progress.h"

namespace lhmap::nn {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Format(const char* fmt, double a) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), fmt, a);
  return buf;
}

double Mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
}

// Linear-interpolated quantile q in [0, 1].
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double at = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(at));
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (at - lo) * (v[hi] - v[lo]);
}

// The estimate after pass `pass` (0: the initial pose); a run that stopped early keeps its last.
Rigid3d PoseAfter(const FrameRun& run, int pass) {
  if (pass == 0) return run.init_cam_from_map;
  const auto& passes = run.result.passes;
  if (passes.empty()) return run.init_cam_from_map;
  return passes[std::min<size_t>(pass, passes.size()) - 1].cam_from_map;
}

Quantiles TimeQuantiles(const std::vector<FrameRun>& frames, double StageTimes::*stage) {
  std::vector<double> ms;
  for (const FrameRun& f : frames) {
    ms.push_back(1000.0 * (stage ? f.result.times.*stage : f.result.times.total()));
  }
  return {Quantile(ms, 0.5), Quantile(ms, 0.95)};
}

// Empirical CDFs of one error, one curve per run, as a PNG.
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

// The map projected at three poses, one panel each, stacked.
cv::Mat OverlayPanels(const KittiSequence& sequence, const MapIndex& index, size_t frame,
                      const LocalizerOptions& o, const std::vector<Rigid3d>& poses,
                      const std::vector<std::string>& labels) {
  const cv::Mat image = sequence.ReadImage(frame);
  const Rigid3d cam_from_velo = sequence.calibration().Cam2FromVelo();
  std::vector<cv::Mat> panels;
  std::vector<Eigen::Vector3f> points;
  for (size_t k = 0; k < poses.size(); ++k) {
    index.Crop(cam_from_velo.Inverse() * poses[k], cam_from_velo, o.crop, &points, nullptr);
    cv::Mat panel =
        DrawDepthOverlay(image, ProjectPoints(points, sequence.camera2(), o.projection), 60.0);
    cv::putText(panel, labels[k], {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, {0, 0, 0}, 4);
    cv::putText(panel, labels[k], {12, 28}, cv::FONT_HERSHEY_SIMPLEX, 0.8, {255, 255, 255}, 2);
    panels.push_back(panel);
  }
  cv::Mat out;
  cv::vconcat(panels, out);
  return out;
}

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out + "\"";
}

std::string Num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

std::string PassStatsJson(const PassStats& s) {
  return "{\"frames\": " + std::to_string(s.frames) +
         ", \"mean_translation_m\": " + Num(s.mean_t_m) +
         ", \"median_translation_m\": " + Num(s.median_t_m) +
         ", \"mean_rotation_deg\": " + Num(s.mean_r_deg) +
         ", \"median_rotation_deg\": " + Num(s.median_r_deg) +
         ", \"failure_rate_4m\": " + Num(s.failure_4m) +
         ", \"failure_rate_3m\": " + Num(s.failure_3m) + ", \"median_abs_translation_m_xyz\": [" +
         Num(s.median_abs_t_m[0]) + ", " + Num(s.median_abs_t_m[1]) + ", " +
         Num(s.median_abs_t_m[2]) + "], \"median_abs_rotation_deg_xyz\": [" +
         Num(s.median_abs_r_deg[0]) + ", " + Num(s.median_abs_r_deg[1]) + ", " +
         Num(s.median_abs_r_deg[2]) + "]}";
}

std::string QuantilesJson(const Quantiles& q) {
  return "{\"median\": " + Num(q.median) + ", \"p95\": " + Num(q.p95) + "}";
}

std::string SafeName(std::string name) {
  for (char& c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  }
  while (!name.empty() && name.back() == '_') name.pop_back();
  return name;
}

}  // namespace

PointMap ReadLocalizationMap(const std::string& path) {
  if (EndsWith(path, ".lhmap")) return ReadLHMap(path).points;
  return ReadPcd(path);
}

std::vector<size_t> SelectFrames(size_t size, int first, int count, int step) {
  if (first < 0 || step < 1) {
    throw std::invalid_argument("frames: first must be >= 0 and step >= 1");
  }
  std::vector<size_t> frames;
  for (size_t f = first; f < size && (count < 0 || static_cast<int>(frames.size()) < count);
       f += step) {
    frames.push_back(f);
  }
  if (frames.empty()) {
    throw std::invalid_argument("no frames selected: first " + std::to_string(first) +
                                " of a sequence with " + std::to_string(size) + " frames");
  }
  return frames;
}

std::vector<FrameRun> LocalizeFrames(Localizer& localizer, const KittiSequence& sequence,
                                     const std::vector<FramePerturbation>& perturbations,
                                     const std::string& label, bool progress, bool grey_images) {
  if (!sequence.has_poses()) {
    throw std::invalid_argument("sequence " + sequence.sequence() +
                                " has no ground-truth poses to perturb");
  }
  for (const FramePerturbation& p : perturbations) {
    if (p.frame >= sequence.size()) {
      throw std::out_of_range("frame " + std::to_string(p.frame) + " is past the end of sequence " +
                              sequence.sequence() + " (" + std::to_string(sequence.size()) +
                              " frames)");
    }
  }
  std::vector<FrameRun> runs;
  ProgressBar bar(label, perturbations.size(), progress);
  std::vector<double> t_err;
  for (const FramePerturbation& p : perturbations) {
    FrameRun run;
    run.frame = p.frame;
    run.gt_cam_from_map = sequence.Cam2FromMap(p.frame);
    run.init_cam_from_map = p.delta * run.gt_cam_from_map;
    cv::Mat image = sequence.ReadImage(p.frame);
    if (grey_images) image = cv::Mat(image.size(), image.type(), cv::Scalar::all(128));
    run.result = localizer.Localize(image, sequence.camera2(), run.init_cam_from_map);
    t_err.push_back(ComputePoseError(run.result.cam_from_map, run.gt_cam_from_map).translation_m);
    runs.push_back(std::move(run));
    bar.Update(runs.size(), "median " + Format("%.3f m", Quantile(t_err, 0.5)));
  }
  bar.Finish();
  return runs;
}

void WriteEstimatedPoses(const std::string& path, const KittiSequence& sequence,
                         const std::vector<FrameRun>& runs) {
  const Rigid3d cam2_from_cam0 = sequence.calibration().Cam2FromCam0();
  std::vector<Rigid3d> map_from_cam0;
  for (const FrameRun& r : runs)
    map_from_cam0.push_back(r.result.cam_from_map.Inverse() * cam2_from_cam0);
  WriteKittiPoses(path, map_from_cam0);
}

void WriteErrorsCsv(const std::string& path, const std::vector<FrameRun>& runs) {
  std::string csv = "frame,pass,translation_error_m,rotation_error_deg,success,reason\n";
  for (const FrameRun& r : runs) {
    for (size_t pass = 0; pass <= r.result.passes.size(); ++pass) {
      const PoseError e = ComputePoseError(PoseAfter(r, static_cast<int>(pass)), r.gt_cam_from_map);
      std::string reason = r.result.reason;
      std::replace(reason.begin(), reason.end(), ',', ';');
      char buf[128];
      std::snprintf(buf, sizeof(buf), "%zu,%zu,%.6f,%.6f,%d,", r.frame, pass, e.translation_m,
                    e.rotation_deg, r.result.success ? 1 : 0);
      csv += buf + reason + "\n";
    }
  }
  WriteTextFileAtomically(path, csv);
}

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
  for (const std::string& m : modes) {
    if (m != "mlp" && m != "ceres" && m != "hybrid") {
      throw std::invalid_argument("eval.modes: '" + m + "' is not one of mlp, ceres, hybrid");
    }
  }
  CheckInRange("eval.overlays", overlays, 0, 100);
  if (report != "markdown" && report != "html") {
    throw std::invalid_argument("eval.report must be markdown or html, got '" + report + "'");
  }
  if (out_dir.empty()) throw std::invalid_argument("eval.out_dir must not be empty");
}

PassStats ComputePassStats(const std::vector<FrameRun>& frames, int pass,
                           bool before_edge_alignment) {
  PassStats s;
  std::vector<double> t, r;
  std::array<std::vector<double>, 3> t_axis, r_axis;
  for (const FrameRun& f : frames) {
    Rigid3d estimate = PoseAfter(f, pass);
    const auto& passes = f.result.passes;
    if (before_edge_alignment && pass > 0 && static_cast<size_t>(pass) == passes.size() &&
        passes.back().edge_alignment_ran) {
      estimate = passes.back().before_edge_alignment;
    }
    const PoseError e = ComputePoseError(estimate, f.gt_cam_from_map);
    t.push_back(e.translation_m);
    r.push_back(e.rotation_deg);
    const Rigid3d err = estimate * f.gt_cam_from_map.Inverse();
    const Eigen::Vector3d rv = QuaternionToRotationVector(err.rotation) * (180.0 / M_PI);
    for (int k = 0; k < 3; ++k) {
      t_axis[k].push_back(std::abs(err.translation[k]));
      r_axis[k].push_back(std::abs(rv[k]));
    }
  }
  for (int k = 0; k < 3; ++k) {
    s.median_abs_t_m[k] = Quantile(t_axis[k], 0.5);
    s.median_abs_r_deg[k] = Quantile(r_axis[k], 0.5);
  }
  s.frames = static_cast<int>(frames.size());
  s.mean_t_m = Mean(t);
  s.median_t_m = Quantile(t, 0.5);
  s.mean_r_deg = Mean(r);
  s.median_r_deg = Quantile(r, 0.5);
  if (!t.empty()) {
    s.failure_4m = std::count_if(t.begin(), t.end(), [](double x) { return x > 4.0; }) /
                   static_cast<double>(t.size());
    s.failure_3m = std::count_if(t.begin(), t.end(), [](double x) { return x > 3.0; }) /
                   static_cast<double>(t.size());
  }
  return s;
}

EvalReport Evaluate(const EvalOptions& eval, const LocalizerOptions& localizer,
                    const PoseNetOptions& network, const TorchRuntimeOptions& runtime,
                    bool progress) {
  eval.Check();
  localizer.Check();
  const KittiSequence sequence(eval.dataset, eval.sequence);
  if (!sequence.has_poses()) {
    throw std::invalid_argument("sequence " + eval.sequence + " of " + eval.dataset +
                                " has no ground-truth poses: it cannot be evaluated");
  }
  std::filesystem::create_directories(eval.out_dir);
  EvalReport report;
  report.perturbations_path = eval.out_dir + "/perturbations.csv";

  // The perturbations: drawn and written, or read; always used as read back from the file, so a
  // rerun with --perturbations reproduces every number.
  std::vector<FramePerturbation> perturbations;
  if (eval.perturbations.empty()) {
    const std::vector<size_t> frames =
        SelectFrames(sequence.size(), eval.first_frame, eval.frame_count, eval.frame_step);
    WritePerturbations(report.perturbations_path,
                       SamplePerturbations(frames, eval.seed, eval.max_t_m, eval.max_r_deg),
                       "lhmap evaluate: sequence " + eval.sequence + ", seed " +
                           std::to_string(eval.seed) + ", uniform +-" + Format("%g", eval.max_t_m) +
                           " m, +-" + Format("%g", eval.max_r_deg) +
                           " deg per axis (docs/conventions.md)\n"
                           "init_cam_from_map = delta * gt_cam_from_map");
    perturbations = ReadPerturbations(report.perturbations_path);
  } else {
    perturbations = ReadPerturbations(eval.perturbations);
    if (std::filesystem::absolute(eval.perturbations) !=
        std::filesystem::absolute(report.perturbations_path)) {
      WritePerturbations(report.perturbations_path, perturbations,
                         "lhmap evaluate: copied from " + eval.perturbations);
    }
  }
  if (perturbations.empty()) {
    throw FileError(eval.perturbations + ": the perturbation file lists no frames");
  }

  const Rigid3d cam_from_velo = sequence.calibration().Cam2FromVelo();
  // Statistics of a run from its frames: errors per pass, stage-time quantiles, success rate.
  auto summarize = [&](EvalRun* run) {
    run->passes.clear();
    for (int pass = 0; pass <= localizer.passes; ++pass) {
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
    run->before_edge_alignment = ComputePassStats(run->frames, localizer.passes, true);
    run->edge_aligned_rate = aligned / static_cast<double>(run->frames.size());
  };
  // Each map is read once; every run's Localizer gets its own copy.
  const PointMap map = ReadLocalizationMap(eval.map);
  auto run_mode = [&](const std::string& name, const std::string& mode, const std::string& map_path,
                      const PointMap& points, const std::vector<FramePerturbation>& list) {
    EvalRun run;
    run.name = name;
    run.mode = mode;
    run.map_path = map_path;
    LocalizerOptions o = localizer;
    o.mode = mode;
    Localizer loc(o, network, runtime, points, cam_from_velo);
    run.map_points = loc.map_size();
    run.frames = LocalizeFrames(loc, sequence, list, name, progress, eval.grey_images);
    summarize(&run);
    return run;
  };
  for (const std::string& mode : eval.modes) {
    report.runs.push_back(run_mode(mode, mode, eval.map, map, perturbations));
  }
  if (!eval.full_map.empty()) {
    std::vector<FramePerturbation> subset;
    for (size_t i = 0; i < perturbations.size(); i += eval.full_map_frame_step) {
      subset.push_back(perturbations[i]);
    }
    // The comparison on the same frames: the LHMap's hybrid run restricted to them.
    report.runs.push_back(run_mode("hybrid (full map)", "hybrid", eval.full_map,
                                   ReadLocalizationMap(eval.full_map), subset));
    const EvalRun& first = report.runs.front();
    EvalRun same;
    same.name = first.mode + " (LHMap, same frames)";
    same.mode = first.mode;
    same.map_path = first.map_path;
    same.map_points = first.map_points;
    for (size_t i = 0; i < first.frames.size(); i += eval.full_map_frame_step) {
      same.frames.push_back(first.frames[i]);
    }
    summarize(&same);
    report.runs.push_back(std::move(same));
  }

  // Per-run files.
  for (const EvalRun& run : report.runs) {
    const std::string stem = eval.out_dir + "/" + SafeName(run.name);
    WriteErrorsCsv(stem + "_errors.csv", run.frames);
    WriteEstimatedPoses(stem + "_poses.txt", sequence, run.frames);
  }

  // CDF plots: initial poses and every run's final pass.
  std::vector<std::string> names = {"initial"};
  std::vector<std::vector<double>> t_err(1), r_err(1);
  for (const FrameRun& f : report.runs.front().frames) {
    const PoseError e = ComputePoseError(f.init_cam_from_map, f.gt_cam_from_map);
    t_err[0].push_back(e.translation_m);
    r_err[0].push_back(e.rotation_deg);
  }
  for (const EvalRun& run : report.runs) {
    names.push_back(run.name + ", pass " + std::to_string(localizer.passes));
    t_err.emplace_back();
    r_err.emplace_back();
    for (const FrameRun& f : run.frames) {
      const PoseError e = ComputePoseError(f.result.cam_from_map, f.gt_cam_from_map);
      t_err.back().push_back(e.translation_m);
      r_err.back().push_back(e.rotation_deg);
    }
  }
  WriteCdfPlot(eval.out_dir + "/cdf_translation.png", "Translation error CDF", "m", names, t_err,
               std::max(0.5, 2.0 * report.runs.front().passes.back().median_t_m + 0.2));
  WriteCdfPlot(eval.out_dir + "/cdf_rotation.png", "Rotation error CDF", "deg", names, r_err,
               std::max(1.0, 2.0 * report.runs.front().passes.back().median_r_deg + 0.5));

  // Overlays of the first run on evenly spread frames.
  std::vector<std::string> overlay_files;
  {
    const MapIndex index(map);
    const EvalRun& run = report.runs.front();
    const int n = std::min<int>(eval.overlays, static_cast<int>(run.frames.size()));
    for (int k = 0; k < n; ++k) {
      const FrameRun& f = run.frames[k * run.frames.size() / n];
      const PoseError e0 = ComputePoseError(f.init_cam_from_map, f.gt_cam_from_map);
      const PoseError e1 = ComputePoseError(f.result.cam_from_map, f.gt_cam_from_map);
      char name[64];
      std::snprintf(name, sizeof(name), "overlay_%06zu.png", f.frame);
      WritePng(eval.out_dir + "/" + name,
               OverlayPanels(sequence, index, f.frame, localizer,
                             {f.gt_cam_from_map, f.init_cam_from_map, f.result.cam_from_map},
                             {"ground truth",
                              "initial: " + Format("%.2f m", e0.translation_m) +
                                  Format(", %.2f deg", e0.rotation_deg),
                              run.name + ": " + Format("%.3f m", e1.translation_m) +
                                  Format(", %.2f deg", e1.rotation_deg)}));
      overlay_files.push_back(name);
    }
  }

  // The table (Markdown; the HTML report wraps the same numbers).
  std::string table =
      "| run | iteration | mean transl. (m) | median transl. (m) | mean rot. (deg) | median rot. "
      "(deg) | fail > 4 m | fail > 3 m |\n|---|---|---|---|---|---|---|---|\n";
  auto table_row = [](const std::string& run, const std::string& iteration, const PassStats& s) {
    return "| " + run + " | " + iteration + " | " + Format("%.3f", s.mean_t_m) + " | " +
           Format("%.3f", s.median_t_m) + " | " + Format("%.3f", s.mean_r_deg) + " | " +
           Format("%.3f", s.median_r_deg) + " | " + Format("%.1f%%", 100 * s.failure_4m) + " | " +
           Format("%.1f%%", 100 * s.failure_3m) + " |\n";
  };
  for (const EvalRun& run : report.runs) {
    for (size_t pass = 0; pass < run.passes.size(); ++pass) {
      if (pass + 1 == run.passes.size() && pass > 0 && run.has_edge_alignment) {
        table += table_row(run.name, std::to_string(pass) + ", before edge alignment",
                           run.before_edge_alignment);
      }
      table += table_row(run.name, pass == 0 ? std::string("initial") : std::to_string(pass),
                         run.passes[pass]);
    }
  }
  std::string timing =
      "| run | frames | map points | pre-processing (ms) | network (ms) | solver (ms) | total (ms) "
      "| success |\n|---|---|---|---|---|---|---|---|\n";
  for (const EvalRun& run : report.runs) {
    if (run.name.find("same frames") != std::string::npos) continue;
    auto q = [](const Quantiles& x) {
      return Format("%.1f", x.median) + " / " + Format("%.1f", x.p95);
    };
    timing += "| " + run.name + " | " + std::to_string(run.frames.size()) + " | " +
              std::to_string(run.map_points) + " | " + q(run.preprocess_ms) + " | " +
              q(run.network_ms) + " | " + q(run.solver_ms) + " | " + q(run.total_ms) + " | " +
              Format("%.1f%%", 100 * run.success_rate) + " |\n";
  }
  std::string edge_note;  // a sentence per run with edge alignment, below the timing table
  for (const EvalRun& run : report.runs) {
    if (!run.has_edge_alignment || run.name.find("same frames") != std::string::npos) continue;
    edge_note += std::string(edge_note.empty() ? "" : " ") + run.name +
                 ": edge alignment (in the solver time) " +
                 Format("%.1f", run.edge_alignment_ms.median) + " / " +
                 Format("%.1f", run.edge_alignment_ms.p95) + " ms; it moved the estimate in " +
                 Format("%.1f%%", 100 * run.edge_aligned_rate) + " of the frames.";
  }
  // Per axis, initial and last pass: which directions the localizer corrects.
  std::string axes =
      "| run | iteration | median abs t_x right (m) | t_y down (m) | t_z forward (m) | r_x pitch "
      "(deg) | r_y yaw (deg) | r_z roll (deg) |\n|---|---|---|---|---|---|---|---|\n";
  for (const EvalRun& run : report.runs) {
    for (size_t pass : {size_t{0}, run.passes.size() - 1}) {
      const PassStats& s = run.passes[pass];
      axes += "| " + run.name + " | " +
              (pass == 0 ? std::string("initial") : std::to_string(pass)) + " | " +
              Format("%.3f", s.median_abs_t_m[0]) + " | " + Format("%.3f", s.median_abs_t_m[1]) +
              " | " + Format("%.3f", s.median_abs_t_m[2]) + " | " +
              Format("%.2f", s.median_abs_r_deg[0]) + " | " +
              Format("%.2f", s.median_abs_r_deg[1]) + " | " +
              Format("%.2f", s.median_abs_r_deg[2]) + " |\n";
    }
  }
  report.table_markdown = table;
  report.timing_markdown = timing;
  report.edge_note = edge_note;
  report.axes_markdown = axes;
  const std::string intro =
      "Sequence " + eval.sequence + " of " + eval.dataset + ", " +
      std::to_string(perturbations.size()) + " frames, initial poses from " +
      report.perturbations_path + ". Map: " + eval.map + " (" +
      std::to_string(report.runs.front().map_points) + " points, " +
      std::to_string(report.runs.front().map_points * 16) +
      " bytes as float32 x y z intensity). Failure: translation error above 4 m (CMRNet++) or "
      "3 m (the paper). Times per frame, all " +
      std::to_string(localizer.passes) + " passes, median / p95." +
      (eval.grey_images
           ? " Ablation: every camera image replaced by uniform grey (eval.grey_images)."
           : "");
  if (eval.report == "markdown") {
    report.report_path = eval.out_dir + "/report.md";
    std::string md = "# lhmap evaluation\n\n" + intro + "\n\n## Errors\n\n" + table +
                     "\n## Errors per axis (camera frame)\n\n" + axes + "\n## Time per stage\n\n" +
                     timing + (edge_note.empty() ? "" : "\n" + edge_note + "\n") +
                     "\n## Error CDFs\n\n![translation](cdf_translation.png)\n"
                     "![rotation](cdf_rotation.png)\n\n## Overlays (ground truth, initial, "
                     "estimate)\n\n";
    for (const std::string& f : overlay_files) md += "![" + f + "](" + f + ")\n";
    WriteTextFileAtomically(report.report_path, md);
  } else {
    report.report_path = eval.out_dir + "/report.html";
    auto to_html = [](const std::string& markdown_table) {
      std::string html = "<table border=\"1\" cellpadding=\"4\">\n";
      size_t row = 0;
      for (const std::string& line : SplitLines(markdown_table)) {
        if (line.empty() || line.rfind("|---", 0) == 0) continue;
        const char* cell = row++ == 0 ? "th" : "td";
        html += "<tr>";
        size_t a = 1;
        while (a < line.size()) {
          const size_t b = line.find('|', a);
          if (b == std::string::npos) break;
          html += std::string("<") + cell + ">" + line.substr(a + 1, b - a - 2) + "</" + cell + ">";
          a = b + 1;
        }
        html += "</tr>\n";
      }
      return html + "</table>\n";
    };
    std::string html =
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>lhmap "
        "evaluation</title></head><body>\n<h1>lhmap evaluation</h1>\n<p>" +
        intro + "</p>\n<h2>Errors</h2>\n" + to_html(table) +
        "<h2>Errors per axis (camera frame)</h2>\n" + to_html(axes) + "<h2>Time per stage</h2>\n" +
        to_html(timing) + (edge_note.empty() ? "" : "<p>" + edge_note + "</p>\n") +
        "<h2>Error CDFs</h2>\n<img src=\"cdf_translation.png\"> <img "
        "src=\"cdf_rotation.png\">\n<h2>Overlays (ground truth, initial, "
        "estimate)</h2>\n";
    for (const std::string& f : overlay_files) html += "<p><img src=\"" + f + "\"></p>\n";
    html += "</body></html>\n";
    WriteTextFileAtomically(report.report_path, html);
  }

  // JSON with every number.
  report.json_path = eval.out_dir + "/report.json";
  std::string json = "{\n  \"sequence\": " + JsonString(eval.sequence) +
                     ",\n  \"dataset\": " + JsonString(eval.dataset) +
                     ",\n  \"perturbations\": " + JsonString(report.perturbations_path) +
                     ",\n  \"frames\": " + std::to_string(perturbations.size()) +
                     ",\n  \"passes\": " + std::to_string(localizer.passes) + ",\n  \"runs\": [";
  for (size_t r = 0; r < report.runs.size(); ++r) {
    const EvalRun& run = report.runs[r];
    json += std::string(r ? "," : "") + "\n    {\"name\": " + JsonString(run.name) +
            ", \"mode\": " + JsonString(run.mode) + ", \"map\": " + JsonString(run.map_path) +
            ", \"map_points\": " + std::to_string(run.map_points) +
            ", \"map_bytes\": " + std::to_string(run.map_points * 16) +
            ", \"frames\": " + std::to_string(run.frames.size()) +
            ", \"success_rate\": " + Num(run.success_rate) +
            ", \"edge_aligned_rate\": " + Num(run.edge_aligned_rate) +
            ", \"edge_alignment_ms\": " + QuantilesJson(run.edge_alignment_ms) +
            ",\n     \"time_ms\": {\"preprocess\": " + QuantilesJson(run.preprocess_ms) +
            ", \"network\": " + QuantilesJson(run.network_ms) +
            ", \"solver\": " + QuantilesJson(run.solver_ms) +
            ", \"total\": " + QuantilesJson(run.total_ms) + "},\n     \"iterations\": [";
    for (size_t p = 0; p < run.passes.size(); ++p) {
      json += std::string(p ? ", " : "") + "\n       " + PassStatsJson(run.passes[p]);
    }
    json += "]";
    if (run.has_edge_alignment) {
      json += ",\n     \"before_edge_alignment\": " + PassStatsJson(run.before_edge_alignment);
    }
    json += "}";
  }
  json += "\n  ]\n}\n";
  WriteTextFileAtomically(report.json_path, json);
  return report;
}

}  // namespace lhmap::nn
