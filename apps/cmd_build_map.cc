// lhmap build-map --dataset ROOT --sequence XX [--poses FILE] [--config FILE] --out map.pcd
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "lhmap/core/point_map.h"
#include "lhmap/mapping/map_build.h"

namespace lhmap::cli {
namespace {

struct BuildMapArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", out, poses;
  bool quiet = false;
};

void Run(const BuildMapArgs& args) {
  Config config = args.config.Load();
  MapBuildOptions options;
  config.Load("map", &options);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("map", options);
  if (MaybePrintConfig(args.config, effective)) return;
  if (args.out.empty()) throw std::invalid_argument("--out is required");
  CheckWritableFolder(args.out);  // before the work (it makes a missing folder)
  const KittiSequence seq(args.dataset, args.sequence, args.poses);
  MapBuildStats stats;
  const PointMap map = BuildMap(seq, options, !args.quiet, &stats);
  WritePcd(args.out, map);
  std::printf(
      "map of sequence %s: %zu scans, %zu raw points -> %zu after per-scan voxel -> %zu "
      "after map voxel -> %zu after outlier removal (%.1f s)\nwrote %s (%.1f MB)\n",
      seq.sequence().c_str(), stats.scans, stats.raw_points, stats.after_scan_voxel,
      stats.after_map_voxel, stats.final_points, stats.seconds, args.out.c_str(),
      16.0 * map.size() / 1e6);
}

}  // namespace

void RegisterBuildMap(CLI::App& app) {
  auto args = std::make_shared<BuildMapArgs>();
  CLI::App* sub = app.add_subcommand(
      "build-map",
      "Build the global LiDAR map of a sequence: scans (de-skewed with map.deskew) into the map "
      "frame with their poses and Tr, ego box removed, voxel grid per scan and over the map, "
      "statistical outlier removal; writes "
      "a binary PCD (x y z intensity) (docs/maps.md)");
  args->config.Register(sub, "map.* keys (docs/maps.md; map.deskew=true for KITTI raw drives)");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option(
      "--poses", args->poses,
      "Poses instead of the dataset's poses/XX.txt: KITTI or CMRNet CSV (e.g. refine-poses')");
  sub->add_option("--out", args->out, "PCD file to write");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
