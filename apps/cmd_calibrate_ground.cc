// lhmap calibrate-ground --dataset ROOT --sequence XX [--poses FILE] --map MAP
//     [--first-frame A --last-frame B] --out ground.yaml
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/pipeline/ground.h"

namespace lhmap::cli {
namespace {

struct CalibrateGroundArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", poses, map, out;
  int first_frame = 0, last_frame = -1;
};

// The frames' camera-2 poses (the camera the localizer estimates).
std::vector<Rigid3d> CameraPoses(const KittiSequence& seq, int first, int last) {
  const int n = static_cast<int>(seq.size());
  const int end = last < 0 ? n - 1 : last;
  if (first < 0 || first > end || end >= n) {
    throw std::invalid_argument("--first-frame " + std::to_string(first) + " / --last-frame " +
                                std::to_string(last) + ": sequence " + seq.sequence() +
                                " has frames 0 to " + std::to_string(n - 1));
  }
  std::vector<Rigid3d> cam_from_map;
  for (int i = first; i <= end; ++i) cam_from_map.push_back(seq.Cam2FromMap(i));
  return cam_from_map;
}

void Run(const CalibrateGroundArgs& args) {
  Config config = args.config.Load();
  pipeline::GroundOptions options;
  config.Load("ground", &options);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("ground", options);
  if (MaybePrintConfig(args.config, effective)) return;
  options.Check();
  CheckWritableFolder(args.out);
  KittiSequence seq(args.dataset, args.sequence);
  if (!args.poses.empty()) seq.UsePoses(args.poses);
  if (!seq.has_poses()) {
    throw std::invalid_argument("sequence " + args.sequence + " of " + args.dataset +
                                " has no poses: give --poses FILE");
  }
  const std::vector<Rigid3d> cam_from_map = CameraPoses(seq, args.first_frame, args.last_frame);
  const PointMap map = ReadLocalizationMap(args.map);
  const pipeline::GroundCalibration c =
      pipeline::CalibrateGround(options, map, cam_from_map, seq.calibration().Cam2FromVelo());
  // The rig's values into the ground section (enabled, with the spreads as its sigmas and the tilt
  // spread as the tilt a pose may keep).
  options.enabled = true;
  options.camera_up = {c.camera_up.x(), c.camera_up.y(), c.camera_up.z()};
  options.height_m = c.height_m;
  options.sigma_height_m = std::max(c.sd_height_m, 1e-3);
  options.sigma_tilt_deg = std::max(c.sd_tilt_deg, 0.01);
  options.tilt_tolerance_deg = options.sigma_tilt_deg;
  Config out;
  out.Store("ground", options);
  out.Save(args.out);
  std::printf(
      "road plane below camera 2 on %d of %zu frames (%d without one)\n"
      "camera_up [%.6f, %.6f, %.6f] (tilt from straight down %.3f deg), height %.4f m\n"
      "spread over the frames: height %.4f m, tilt %.3f deg (written as ground.sigma_height_m / "
      "sigma_tilt_deg, at least 0.001 m / 0.01 deg; the tilt's also as tilt_tolerance_deg)\n"
      "wrote %s\n",
      c.frames, cam_from_map.size(), c.frames_without, c.camera_up.x(), c.camera_up.y(),
      c.camera_up.z(), std::acos(std::min(1.0, -c.camera_up.y())) * 180.0 / M_PI, c.height_m,
      c.sd_height_m, c.sd_tilt_deg, args.out.c_str());
}

}  // namespace

void RegisterCalibrateGround(CLI::App& app) {
  auto args = std::make_shared<CalibrateGroundArgs>();
  CLI::App* sub = app.add_subcommand(
      "calibrate-ground",
      "Measure the rig's height and tilt above the road from frames with known poses: the road "
      "plane fitted to the map below camera 2 at each pose; writes the localizer's `ground` "
      "section (docs/localizer.md, \"The ground step\")");
  args->config.Register(sub, "ground.* keys: the first guess and the fit's settings");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--poses", args->poses,
                  "Poses, KITTI or CMRNet CSV (default: the dataset's poses/XX.txt)");
  sub->add_option("--map", args->map, "The map (.pcd or .lhmap) the localizer will use")
      ->required();
  sub->add_option("--first-frame", args->first_frame, "First frame used")->capture_default_str();
  sub->add_option("--last-frame", args->last_frame, "Last frame used (-1: the sequence's last)")
      ->capture_default_str();
  sub->add_option("--out", args->out, "YAML file to write (a `ground` section)")->required();
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
