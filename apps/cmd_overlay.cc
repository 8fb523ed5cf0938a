// lhmap overlay / lhmap project: a frame's LiDAR scan or a map projected into camera 2, as an
// overlay PNG (with an alignment score) or a KITTI depth PNG.
#include <cstdio>
#include <iostream>
#include <memory>
#include <opencv2/imgcodecs.hpp>

#include "cli_common.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/kitti.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/core/point_map.h"
#include "lhmap/core/projection.h"

namespace lhmap::cli {
namespace {

struct ProjectArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", perturb, out, map, poses;
  size_t frame = 0;
  uint64_t seed = 1;
  bool score = false;
  double max_depth_m = 80.0;
};

// The frame's points in camera 2 at the ground truth (or a seeded perturbation of it).
struct FrameProjection {
  cv::Mat image;
  DepthImage depth;
  Rigid3d delta;  // applied perturbation (identity without --perturb)
};

// The config's projection and crop sections; with --print-config they are printed instead (false).
bool LoadSections(const ProjectArgs& args, ProjectionOptions* projection, CropOptions* crop) {
  Config config = args.config.Load();
  config.Load("projection", projection);
  config.Load("crop", crop);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("projection", *projection);
  effective.Store("crop", *crop);
  return !MaybePrintConfig(args.config, effective);
}

FrameProjection ProjectFrame(const ProjectArgs& args, const ProjectionOptions& projection,
                             const CropOptions& crop) {
  const KittiSequence seq(args.dataset, args.sequence, args.poses);
  FrameProjection out;
  out.image = seq.ReadImage(args.frame);
  if (!args.perturb.empty()) {
    double max_t, max_r;
    ParsePerturbation(args.perturb, &max_t, &max_r);
    out.delta =
        SamplePerturbations({static_cast<size_t>(args.frame)}, args.seed, max_t, max_r)[0].delta;
  }
  const Rigid3d cam2_from_velo = seq.calibration().Cam2FromVelo();
  std::vector<Eigen::Vector3f> points_in_cam;
  if (args.map.empty()) {
    // The frame's own scan, seen from the (perturbed) camera.
    const Rigid3d cam_from_velo = out.delta * cam2_from_velo;
    const LidarScan scan = seq.ReadScan(args.frame);
    points_in_cam.reserve(scan.size());
    const Eigen::Matrix3f r = cam_from_velo.rotation.toRotationMatrix().cast<float>();
    const Eigen::Vector3f t = cam_from_velo.translation.cast<float>();
    for (const auto& p : scan.points) points_in_cam.push_back(r * p + t);
  } else {
    // The local map cropped and projected at the (perturbed) camera pose.
    const PointMap map = ReadPcd(args.map);
    const MapIndex index(map);
    const Rigid3d cam_from_map = out.delta * seq.Cam2FromMap(args.frame);
    index.Crop(cam2_from_velo.Inverse() * cam_from_map, cam2_from_velo, crop, &points_in_cam,
               nullptr);
  }
  out.depth = ProjectPoints(points_in_cam, seq.camera2(), projection);
  return out;
}

void RunOverlay(const ProjectArgs& args, const ProjectionOptions& projection,
                const CropOptions& crop) {
  const FrameProjection p = ProjectFrame(args, projection, crop);
  if (!args.out.empty()) {
    WritePng(args.out, DrawDepthOverlay(p.image, p.depth, args.max_depth_m));
    std::cout << "wrote " << args.out << " (" << p.depth.occupied.size() << " projected points)\n";
  }
  if (args.score) std::printf("alignment_score %.4f\n", AlignmentScore(p.image, p.depth));
}

void RunProject(const ProjectArgs& args) {
  ProjectionOptions projection;
  CropOptions crop;
  if (!LoadSections(args, &projection, &crop)) return;
  const FrameProjection p = ProjectFrame(args, projection, crop);
  WriteKittiDepthPng(args.out, p.depth.depth_m);
  std::cout << "wrote " << args.out << " (" << p.depth.occupied.size()
            << " pixels with depth, uint16 metres*256)\n";
}

void AddCommon(CLI::App* sub, ProjectArgs* args) {
  args->config.Register(sub, "projection.* and crop.* keys (docs/maps.md, docs/config.md)");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--frame", args->frame, "Frame index")->capture_default_str();
  sub->add_option("--perturb", args->perturb,
                  "Perturb the pose: T_M,R_DEG uniform per axis, e.g. 0.3,1.5 (camera frame)");
  sub->add_option("--seed", args->seed, "Seed of the perturbation")->capture_default_str();
  sub->add_option("--map", args->map,
                  "Project this map (PCD from build-map), cropped around the pose, instead of the "
                  "frame's own scan");
  sub->add_option("--poses", args->poses,
                  "Poses instead of the dataset's poses/XX.txt: KITTI or CMRNet CSV (e.g. "
                  "refine-poses')");
}

}  // namespace

void RegisterOverlay(CLI::App& app) {
  auto args = std::make_shared<ProjectArgs>();
  CLI::App* sub = app.add_subcommand(
      "overlay",
      "Draw a frame's LiDAR scan, or a map cropped around the pose, projected into camera 2 over "
      "its image, colour-coded by depth; optionally print the alignment score of depth edges "
      "against image edges");
  AddCommon(sub, args.get());
  sub->add_option("--out", args->out, "Overlay PNG to write");
  sub->add_flag("--score", args->score, "Print the alignment score (higher is better aligned)");
  sub->add_option("--max-depth", args->max_depth_m, "Depth of the far end of the colour map (m)")
      ->capture_default_str();
  sub->callback([args] {
    ProjectionOptions projection;
    CropOptions crop;
    if (!LoadSections(*args, &projection, &crop)) return;
    if (args->out.empty() && !args->score) throw std::invalid_argument("give --out and/or --score");
    RunOverlay(*args, projection, crop);
  });
  auto pargs = std::make_shared<ProjectArgs>();
  CLI::App* psub = app.add_subcommand(
      "project",
      "Project a frame's LiDAR scan, or a map cropped around the pose, into camera 2 and write a "
      "KITTI depth-benchmark PNG (uint16, metres x 256, 0 = empty)");
  AddCommon(psub, pargs.get());
  psub->add_option("--out-depth", pargs->out, "Depth PNG to write")->required();
  psub->callback([pargs] { RunProject(*pargs); });
}

}  // namespace lhmap::cli
