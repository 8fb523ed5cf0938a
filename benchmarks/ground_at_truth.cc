// How far the ground step (lhmap/pipeline/ground.h) moves a pose that starts at the ground truth,
// and how long it takes, on the frames of a KITTI-format sequence (docs/real_frames.md): per frame,
// the map cropped below camera 2 at the truth as the localizer crops it, FitGroundPlane and
// SnapToGround with a config's `ground` section (e.g. a localizer config, or what
// `lhmap calibrate-ground` wrote), and the snap's step from the truth, for the truth as an
// estimate from a solve and as one without. Prints the medians, p95 and
// maxima over the frames, and the median time of crop + fit + snap (a timing app: run it on a
// quiet machine, it warms up on the first frame).
//
//   ground_at_truth --dataset ../shared/data/kitti-raw-0009 --sequence 90
//     --poses out/real/poses_refined.txt --map out/real/map.lhmap
//     --config configs/eval/kitti.yaml --first-frame 36
#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>

#include "lhmap/core/config.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/point_map.h"
#include "lhmap/pipeline/ground.h"
#include "lhmap/pipeline/statistics.h"

namespace {

using lhmap::pipeline::Quantile;

struct Args {
  std::string dataset, sequence = "00", poses, map, config;
  int first_frame = 0, last_frame = -1;
};

void Run(const Args& args) {
  lhmap::pipeline::GroundOptions options;
  if (!args.config.empty()) {
    lhmap::Config config = lhmap::Config::FromFile(args.config);
    config.Load("ground", &options);
  }
  options.Check();
  lhmap::KittiSequence seq(args.dataset, args.sequence);
  if (!args.poses.empty()) seq.UsePoses(args.poses);
  if (!seq.has_poses()) throw std::invalid_argument("the sequence has no poses: give --poses");
  const lhmap::MapIndex index(lhmap::ReadLocalizationMap(args.map));
  const lhmap::Rigid3d cam_from_velo = seq.calibration().Cam2FromVelo();
  const lhmap::CropOptions crop = lhmap::pipeline::GroundCrop(options, cam_from_velo);
  const int last = args.last_frame < 0 ? static_cast<int>(seq.size()) - 1 : args.last_frame;
  // The step from the truth for an estimate from a solve (a tilt within ground.tilt_tolerance_deg
  // kept) and for one without a solve of its own (turned to camera_up whole).
  std::vector<double> step_m[2], step_deg[2], ms;
  int without = 0;
  std::vector<Eigen::Vector3f> points;
  for (int i = args.first_frame; i <= last; ++i) {
    const lhmap::Rigid3d truth = seq.Cam2FromMap(i);
    const auto t0 = std::chrono::steady_clock::now();
    index.Crop(cam_from_velo.Inverse() * truth, cam_from_velo, crop, &points, nullptr);
    const std::optional<lhmap::pipeline::GroundPlane> plane =
        lhmap::pipeline::FitGroundPlane(options, points);
    const lhmap::Rigid3d snapped =
        plane ? lhmap::pipeline::SnapToGround(options, *plane, truth,
                                              lhmap::pipeline::TiltSource::kSolve)
              : truth;
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (i > args.first_frame) ms.push_back(1000.0 * seconds);  // the first warms up
    if (!plane) {
      ++without;
      continue;
    }
    const lhmap::Rigid3d whole =
        lhmap::pipeline::SnapToGround(options, *plane, truth, lhmap::pipeline::TiltSource::kNone);
    int k = 0;
    for (const lhmap::Rigid3d& pose : {snapped, whole}) {
      const lhmap::PoseError e = lhmap::ComputePoseError(pose, truth);
      step_m[k].push_back(e.translation_m);
      step_deg[k].push_back(e.rotation_deg);
      ++k;
    }
  }
  std::printf("ground step at the truth, frames %d-%d of sequence %s: a plane at %zu, none at %d\n",
              args.first_frame, last, seq.sequence().c_str(), step_m[0].size(), without);
  const std::string what[2] = {"an estimate from a solve (tilt_tolerance_deg " +
                                   std::to_string(options.tilt_tolerance_deg) + ")",
                               "an estimate without a solve (tilt turned whole)"};
  for (int k = 0; k < 2; ++k) {
    std::printf(
        "step from the truth, %s: median %.4f m / %.3f deg, p95 %.4f m / %.3f deg, max "
        "%.4f m / %.3f deg\n",
        what[k].c_str(), Quantile(step_m[k], 0.5), Quantile(step_deg[k], 0.5),
        Quantile(step_m[k], 0.95), Quantile(step_deg[k], 0.95), Quantile(step_m[k], 1.0),
        Quantile(step_deg[k], 1.0));
  }
  std::printf("crop + fit + snap: median %.2f ms a frame\n", Quantile(ms, 0.5));
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"How far the ground step moves a pose that starts at the ground truth"};
  Args args;
  app.add_option("--dataset", args.dataset, "KITTI dataset root")->required();
  app.add_option("--sequence", args.sequence, "Sequence")->capture_default_str();
  app.add_option("--poses", args.poses, "Poses (KITTI or CMRNet CSV) in place of the dataset's");
  app.add_option("--map", args.map, "The map (.pcd or .lhmap)")->required();
  app.add_option("--config", args.config, "YAML with a `ground` section (else the defaults)");
  app.add_option("--first-frame", args.first_frame, "First frame")->capture_default_str();
  app.add_option("--last-frame", args.last_frame, "Last frame (-1: the last)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    Run(args);
  } catch (const std::exception& e) {
    std::cerr << "ground_at_truth: error: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
