// lhmap make-lhmap --dataset ROOT --sequence XX --map map.pcd --model FILE --out seq.lhmap
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "lhmap/nn/make_lhmap.h"

namespace lhmap::cli {
namespace {

struct MakeLHMapArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", map, model, out, poses, select = "network";
  int points_per_frame = 5000;
  bool quiet = false;
};

void Run(const MakeLHMapArgs& args) {
  Config config = args.config.Load();
  nn::PoseNetOptions network;
  nn::LHMapNetOptions lhmap;
  nn::SampleOptions samples;
  nn::MakeLHMapOptions options;
  options.select = args.select;
  options.points_per_frame = args.points_per_frame;
  network = nn::LoadPoseNetOptions(config);  // the preset's defaults, then the keys
  config.Load("lhmap", &lhmap);
  config.Load("samples", &samples);
  config.Load("make_lhmap", &options);
  config.RejectUnusedSections();
  if (options.select == "network" && args.model.empty()) {
    throw std::invalid_argument("--model is required with --select network");
  }
  // The ground-truth pose, so that the selection does not depend on a random perturbation.
  samples.input_height = network.input_height;
  samples.input_width = network.input_width;
  samples.max_t_m = 0.0;
  samples.max_r_deg = 0.0;
  samples.noise_levels.clear();
  const nn::SequenceSamples data(args.dataset, args.sequence, args.map, samples, args.poses);
  const LHMapFile lhmap_file =
      nn::MakeLHMap(data, args.model, lhmap, network, options, !args.quiet);
  WriteLHMap(args.out, lhmap_file);
  WritePcd(args.out + ".pcd", lhmap_file.points);
  const double raw_mb = 16.0 * lhmap_file.source_points / 1e6;
  const double lhmap_mb = 16.0 * lhmap_file.points.size() / 1e6;
  std::printf(
      "raw map: %llu points, %.2f MB (x y z intensity float32)\nLHMap (%s, %d per frame): "
      "%zu points, %.2f MB, %.1f%% smaller\nwrote %s and %s.pcd\n",
      static_cast<unsigned long long>(lhmap_file.source_points), raw_mb, options.select.c_str(),
      options.points_per_frame, lhmap_file.points.size(), lhmap_mb,
      raw_mb > 0 ? 100.0 * (1.0 - lhmap_mb / raw_mb) : 0.0, args.out.c_str(), args.out.c_str());
}

}  // namespace

void RegisterMakeLHMap(CLI::App& app) {
  auto args = std::make_shared<MakeLHMapArgs>();
  CLI::App* sub = app.add_subcommand(
      "make-lhmap",
      "Keep the N hottest map points per frame (LHMap network) or N random visible ones "
      "(--select random, the paper's baseline); write their union as an LHMap file plus a PCD");
  args->config.Register(sub, "network.*, lhmap.*, samples.*, make_lhmap.* keys");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--map", args->map, "Map PCD from build-map (default: built from the scans)");
  sub->add_option(
      "--poses", args->poses,
      "Poses instead of the dataset's poses/XX.txt: KITTI or CMRNet CSV (e.g. refine-poses')");
  sub->add_option("--model", args->model, "LHMap network checkpoint (lhmap train, model lhmap)");
  sub->add_option("--select", args->select, "network | random")->capture_default_str();
  sub->add_option("--points-per-frame", args->points_per_frame, "N")->capture_default_str();
  sub->add_option("--out", args->out, "LHMap file to write (and OUT.pcd)")->required();
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
