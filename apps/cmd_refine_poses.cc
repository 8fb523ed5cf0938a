// lhmap refine-poses --dataset ROOT --sequence XX [--poses FILE] --out poses.txt
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "lhmap/core/kitti.h"
#include "lhmap/mapping/refine_poses.h"

namespace lhmap::cli {
namespace {

struct RefinePosesArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", poses, out;
  bool quiet = false;
};

void Run(const RefinePosesArgs& args) {
  Config config = args.config.Load();
  PoseRefinementOptions options;
  OverlapOptions overlap;
  config.Load("refine_poses", &options);
  config.Load("overlap", &overlap);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("refine_poses", options);
  effective.Store("overlap", overlap);
  if (MaybePrintConfig(args.config, effective)) return;
  CheckWritableFolder(args.out);
  KittiSequence seq(args.dataset, args.sequence);
  if (!args.poses.empty()) seq.UsePoses(args.poses);
  if (!seq.has_poses()) {
    throw std::invalid_argument("sequence " + args.sequence + " of " + args.dataset +
                                " has no poses to refine: give --poses FILE");
  }
  const double before = MedianPointToPlaneOverlap(seq, seq.map_from_cam0(), overlap);
  const PoseRefinementResult r = RefinePoses(seq, seq.map_from_cam0(), options, !args.quiet);
  const double after = MedianPointToPlaneOverlap(seq, r.map_from_cam0, overlap);
  WriteKittiPoses(args.out, r.map_from_cam0);
  double moved_m = 0.0;
  for (size_t i = 0; i < seq.size(); ++i) {
    moved_m = std::max(moved_m, TranslationDistance(r.map_from_cam0[i], seq.MapFromCam0(i)));
  }
  std::printf(
      "refined %zu poses of sequence %s (%s, %d passes, %d registrations, %d rejected, %.1f s); "
      "largest change %.3f m\npoint-to-plane overlap of scans %d frames apart (median): "
      "%.4f m before, %.4f m after\nwrote %s\n",
      seq.size(), seq.sequence().c_str(), EnumToString(options.method).c_str(), options.passes,
      r.registrations, r.rejected, r.seconds, moved_m, overlap.frame_gap, before, after,
      args.out.c_str());
}

}  // namespace

void RegisterRefinePoses(CLI::App& app) {
  auto args = std::make_shared<RefinePosesArgs>();
  CLI::App* sub = app.add_subcommand(
      "refine-poses",
      "Refine a sequence's poses by LiDAR registration: each scan to a local map of its "
      "neighbours (PCL GICP or NDT), seeded by the given poses' motion, frame 0 fixed; prints "
      "the scans' point-to-plane overlap before and after and writes KITTI poses (docs/maps.md)");
  args->config.Register(sub, "refine_poses.* and overlap.* keys (docs/maps.md)");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--poses", args->poses,
                  "Poses to refine, KITTI or CMRNet CSV (default: the dataset's poses/XX.txt)");
  sub->add_option("--out", args->out, "Refined poses to write (KITTI poses format)")->required();
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
