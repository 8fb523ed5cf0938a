// How far the edge alignment (solver/edge_align.h) moves a pose that starts at the ground truth,
// or at a seeded perturbation of it, on the frames of a KITTI-format sequence
// (docs/real_frames.md): per frame, the map cropped at the start as the localizer crops it,
// AlignToImageEdges with the options of a config's `edge_alignment` section, and its step from the
// start and error from the truth. Prints medians and p95 over the frames. On a real sequence this
// says whether the alignment's cost has its minimum at the truth.
//
//   edge_alignment_at_truth --dataset ../shared/data/kitti-raw-0009 --sequence 90
//     --poses out/real/poses_refined.txt --map out/real/map.pcd [--perturb 0.1,0.5 --seed 1]
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <opencv2/imgproc.hpp>

#include "lhmap/core/config.h"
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

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Edge alignment from the ground truth (or near it): how far it moves the pose"};
  std::string dataset, sequence = "00", poses, map, config_path, perturb = "0,0";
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
    std::vector<double> step_m, step_deg, start_err_m, err_m, err_deg;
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
    }
    std::printf(
        "%zu frames, start +-%g m / +-%g deg per axis (seed %llu): aligned %d\n"
        "| | median | p95 |\n|---|---|---|\n"
        "| step from the start (m) | %.4f | %.4f |\n| step from the start (deg) | %.3f | %.3f |\n"
        "| start error (m) | %.4f | %.4f |\n| error after (m) | %.4f | %.4f |\n"
        "| error after (deg) | %.3f | %.3f |\n",
        starts.size(), max_t, max_r, static_cast<unsigned long long>(seed), aligned,
        Quantile(step_m, 0.5), Quantile(step_m, 0.95), Quantile(step_deg, 0.5),
        Quantile(step_deg, 0.95), Quantile(start_err_m, 0.5), Quantile(start_err_m, 0.95),
        Quantile(err_m, 0.5), Quantile(err_m, 0.95), Quantile(err_deg, 0.5),
        Quantile(err_deg, 0.95));
  } catch (const std::exception& e) {
    std::cerr << "edge_alignment_at_truth: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
