// lhmap posegraph-demo: drifting odometry plus lhmap relocalization factors in a Ceres pose graph.
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "lhmap/core/kitti.h"
#include "lhmap/solver/posegraph_demo.h"

namespace lhmap::cli {
namespace {

struct PoseGraphDemoArgs {
  ConfigArgs config;
  std::string out_dir;
};

void Run(const PoseGraphDemoArgs& args) {
  Config config = args.config.Load();
  PoseGraphDemoOptions options;
  config.Load("posegraph", &options);
  config.RejectUnusedSections();
  if (MaybePrintConfig(args.config, [&] {
        Config effective;
        effective.Store("posegraph", options);
        return effective;
      }())) {
    return;
  }
  const PoseGraphDemoResult r = RunPoseGraphDemo(options);
  std::printf(
      "pose graph: %d keyframes, %d odometry factors, %d relocalization factors "
      "(%d outliers)\n",
      options.num_poses, options.num_poses - 1, r.num_relocalizations, r.num_outliers);
  std::printf("solved with SPARSE_NORMAL_CHOLESKY in %d iterations, %.3f s (%s)\n", r.iterations,
              r.solve_time_s, r.converged ? "converged" : "not converged");
  std::printf("ATE (RMSE of positions)  odometry only: %.3f m   with relocalization: %.3f m\n",
              r.ate_odometry_m, r.ate_optimized_m);
  if (!args.out_dir.empty()) {
    // Body poses in the KITTI format (map_from_body per line), for plotting with any KITTI tool.
    WriteKittiPoses(args.out_dir + "/gt.txt", r.gt_map_from_body);
    WriteKittiPoses(args.out_dir + "/odometry.txt", r.odometry_map_from_body);
    WriteKittiPoses(args.out_dir + "/optimized.txt", r.optimized_map_from_body);
    std::printf("wrote %s/{gt,odometry,optimized}.txt\n", args.out_dir.c_str());
  }
}

}  // namespace

void RegisterPoseGraphDemo(CLI::App& app) {
  auto args = std::make_shared<PoseGraphDemoArgs>();
  CLI::App* sub = app.add_subcommand(
      "posegraph-demo",
      "Simulate a drive with drifting odometry, add lhmap relocalization factors to a Ceres pose "
      "graph and print the ATE before and after (docs/slam_factor.md)");
  args->config.Register(sub, "configs/posegraph_demo.yaml keys, all optional");
  sub->add_option("--out", args->out_dir,
                  "Folder for gt.txt, odometry.txt and optimized.txt (KITTI pose format)")
      ->check(CLI::ExistingDirectory);
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
