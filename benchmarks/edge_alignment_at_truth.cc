// How far the edge alignment (solver/edge_align.h) moves a pose that starts at the ground truth,
// or at a seeded perturbation of it, on the frames of a KITTI-format sequence
// (docs/real_frames.md): per frame, the map cropped at the start as the localizer crops it,
// AlignToImageEdges with the options of a config's `edge_alignment` section, and its step from the
// start and error from the truth. Prints medians and p95 over the frames (with the gate's
// contrast, EdgeAlignOptions::min_contrast), optionally a per-frame CSV (--csv) and overlays of
// the edges (--overlays). On a real sequence this says whether the alignment's cost has its
// minimum at the truth (--set edge_alignment.min_contrast=0 shows the ungated alignment).
//
//   edge_alignment_at_truth --dataset ../shared/data/kitti-raw-0009 --sequence 90
//     --poses out/real/poses_refined.txt --map out/real/map.pcd [--perturb 0.1,0.5 --seed 1]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <opencv2/imgproc.hpp>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/core/point_map.h"
#include "lhmap/solver/edge_align.h"

namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1) + 0.5)];
}

// The image's edges and the map's edge points of each kind at cam_from_map, as a PNG.
void WriteOverlay(const lhmap::EdgeAlignOptions& options, const lhmap::PinholeCamera& camera,
                  const cv::Mat& grey, const std::vector<Eigen::Vector3f>& points,
                  const std::vector<float>& intensity, const lhmap::Rigid3d& cam_from_map,
                  const std::string& path) {
  const cv::Mat field = lhmap::EdgeDistanceField(options, grey);
  cv::Mat canvas;
  cv::cvtColor(grey / 3, canvas, cv::COLOR_GRAY2BGR);
  canvas.setTo(cv::Scalar(255, 255, 255), field == 0);
  auto draw = [&](bool reflectance, const cv::Scalar& colour) {
    lhmap::EdgeAlignOptions kind = options;
    kind.reflectance_edges = reflectance;
    kind.depth_edges = !reflectance;
    for (const Eigen::Vector3d& x :
         lhmap::SelectEdgePoints(kind, camera, points, intensity, cam_from_map)) {
      const Eigen::Vector3d p = cam_from_map * x;
      if (p.z() <= 0.0) continue;
      const Eigen::Vector2d uv = camera.Project(p);
      cv::circle(canvas, cv::Point(static_cast<int>(uv.x()), static_cast<int>(uv.y())), 1, colour,
                 cv::FILLED);
    }
  };
  draw(true, cv::Scalar(0, 0, 255));
  draw(false, cv::Scalar(0, 255, 0));
  lhmap::WritePng(path, canvas);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Edge alignment from the ground truth (or near it): how far it moves the pose"};
  std::string dataset, sequence = "00", poses, map, config_path, perturb = "0,0", csv_path,
                       overlay_dir;
  std::vector<std::string> overrides;
  uint64_t seed = 1;
  int step = 1;
  app.add_option("--dataset", dataset, "KITTI dataset root")->required();
  app.add_option("--sequence", sequence)->capture_default_str();
  app.add_option("--poses", poses, "Ground-truth poses (default: the dataset's)");
  app.add_option("--map", map, "Map PCD or LHMap file")->required();
  app.add_option("--config", config_path, "YAML with edge_alignment and crop sections");
  app.add_option("--set", overrides, "section.key=value overrides")->take_all();
  app.add_option("--perturb", perturb, "Start: the truth perturbed by T_M,R_DEG per axis")
      ->capture_default_str();
  app.add_option("--seed", seed)->capture_default_str();
  app.add_option("--step", step, "Every k-th frame")->capture_default_str();
  app.add_option("--csv", csv_path,
                 "Per-frame rows: frame, aligned, edge points, mean edge distance at the start and "
                 "after (px), contrast, step (m, deg), error after (m, deg)");
  app.add_option("--overlays", overlay_dir,
                 "Folder for one PNG per frame: the image's edges (white) and the edge points at "
                 "the start, reflectance pairs (red) and occluding contours (green)");
  CLI11_PARSE(app, argc, argv);
  try {
    lhmap::Config config =
        config_path.empty() ? lhmap::Config() : lhmap::Config::FromFile(config_path);
    config.ApplyOverrides(overrides);
    lhmap::EdgeAlignOptions options;
    lhmap::CropOptions crop;
    config.Load("edge_alignment", &options);
    config.Load("crop", &crop);
    double max_t = 0, max_r = 0;
    lhmap::ParsePerturbation(perturb, &max_t, &max_r);
    const lhmap::KittiSequence seq(dataset, sequence, poses);
    const lhmap::PointMap points = lhmap::ReadLocalizationMap(map);
    const lhmap::MapIndex index(points);
    const lhmap::Rigid3d cam_from_velo = seq.calibration().Cam2FromVelo();
    const std::vector<size_t> frames = lhmap::SelectFrames(seq.size(), 0, -1, step);
    const auto starts = lhmap::SamplePerturbations(frames, seed, max_t, max_r);
    std::vector<double> step_m, step_deg, start_err_m, err_m, err_deg, improvement, contrast;
    std::string csv =
        "frame,aligned,edge_points,start_distance_px,final_distance_px,contrast,step_m,step_deg,"
        "error_m,error_deg\n";
    int aligned = 0;
    std::vector<Eigen::Vector3f> in_cam;
    std::vector<uint32_t> ids;
    for (const lhmap::FramePerturbation& s : starts) {
      const lhmap::Rigid3d gt = seq.Cam2FromMap(s.frame);
      lhmap::Rigid3d pose = s.delta * gt;
      const lhmap::Rigid3d start = pose;
      index.Crop(cam_from_velo.Inverse() * start, cam_from_velo, crop, &in_cam, &ids);
      std::vector<Eigen::Vector3f> local;
      std::vector<float> intensity;
      for (uint32_t id : ids) {
        local.push_back(points.points[id]);
        intensity.push_back(points.intensity.empty() ? 0.0f : points.intensity[id]);
      }
      cv::Mat grey;
      cv::cvtColor(seq.ReadImage(s.frame), grey, cv::COLOR_BGR2GRAY);
      if (!overlay_dir.empty()) {
        WriteOverlay(options, seq.camera2(), grey, local, intensity, start,
                     overlay_dir + "/" + std::to_string(s.frame) + ".png");
      }
      const lhmap::EdgeAlignSummary r =
          lhmap::AlignToImageEdges(options, seq.camera2(), grey, local, intensity, &pose);
      aligned += r.aligned;
      const lhmap::PoseError moved = lhmap::ComputePoseError(pose, start);
      const lhmap::PoseError e = lhmap::ComputePoseError(pose, gt);
      step_m.push_back(moved.translation_m);
      step_deg.push_back(moved.rotation_deg);
      start_err_m.push_back(lhmap::ComputePoseError(start, gt).translation_m);
      err_m.push_back(e.translation_m);
      err_deg.push_back(e.rotation_deg);
      if (r.start_mean_distance_px > 0.0) {
        improvement.push_back(1.0 - r.final_mean_distance_px / r.start_mean_distance_px);
      }
      contrast.push_back(r.contrast);
      char row[256];
      std::snprintf(row, sizeof(row), "%zu,%d,%d,%.4f,%.4f,%.4f,%.5f,%.4f,%.5f,%.4f\n", s.frame,
                    r.aligned ? 1 : 0, r.num_points, r.start_mean_distance_px,
                    r.final_mean_distance_px, r.contrast, moved.translation_m, moved.rotation_deg,
                    e.translation_m, e.rotation_deg);
      csv += row;
    }
    if (!csv_path.empty()) lhmap::WriteTextFileAtomically(csv_path, csv);
    std::printf(
        "%zu frames, start +-%g m / +-%g deg per axis (seed %llu): aligned %d\n"
        "| | median | p95 |\n|---|---|---|\n"
        "| step from the start (m) | %.4f | %.4f |\n| step from the start (deg) | %.3f | %.3f |\n"
        "| start error (m) | %.4f | %.4f |\n| error after (m) | %.4f | %.4f |\n"
        "| error after (deg) | %.3f | %.3f |\n"
        "| the solve's fall of the mean edge distance | %.3f | %.3f |\n"
        "| contrast at the aligned pose | %.3f | %.3f |\n",
        starts.size(), max_t, max_r, static_cast<unsigned long long>(seed), aligned,
        Quantile(step_m, 0.5), Quantile(step_m, 0.95), Quantile(step_deg, 0.5),
        Quantile(step_deg, 0.95), Quantile(start_err_m, 0.5), Quantile(start_err_m, 0.95),
        Quantile(err_m, 0.5), Quantile(err_m, 0.95), Quantile(err_deg, 0.5),
        Quantile(err_deg, 0.95), Quantile(improvement, 0.5), Quantile(improvement, 0.95),
        Quantile(contrast, 0.5), Quantile(contrast, 0.95));
  } catch (const std::exception& e) {
    std::cerr << "edge_alignment_at_truth: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
