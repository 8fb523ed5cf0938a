// lhmap make-lhmap --dataset ROOT --sequence XX --map map.pcd --model FILE --out seq.lhmap
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli_common.h"
#include "lhmap/nn/make_lhmap.h"

namespace lhmap::cli {
namespace {

struct MakeLHMapArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", map, model, out, poses, select = "network";
  int points_per_frame = 5000, max_points = 0, format_version = 3;
  bool compact = false, quiet = false;
};

// The LHMap against the voxel map, in points and in bytes (the map's PCD as given, or as a binary
// PCD of x y z intensity when the map was built from the scans), and the time per frame.
void PrintSizes(const MakeLHMapArgs& args, const LHMapFile& lhmap, const nn::MakeLHMapOptions& o,
                double seconds_per_frame) {
  std::error_code ec;
  const auto map_file = std::filesystem::file_size(args.map, ec);
  const double map_mb = (ec ? 16.0 * lhmap.source_points : map_file) / 1e6;  // no --map: ec
  const double lhmap_mb = std::filesystem::file_size(args.out) / 1e6;
  const double kept = lhmap.source_points ? double(lhmap.points.size()) / lhmap.source_points : 0;
  std::printf("voxel map: %llu points, %.2f MB%s\n",
              static_cast<unsigned long long>(lhmap.source_points), map_mb,
              ec ? " (as a binary PCD)" : " (its PCD)");
  std::string per_frame =
      o.select == "edges" ? "" : ", " + std::to_string(o.points_per_frame) + " per frame";
  if (o.select == "network" && o.image_tile_px > 0) {
    per_frame += " by " + std::to_string(o.image_tile_px) + " px image tiles";
  }
  std::printf(
      "%s (%s%s%s): %zu points (%.1f%% fewer), %.3f MB (%.1f%% smaller), %.0f ms per frame\n",
      o.select == "edges" ? "edge layer" : "LHMap", o.select.c_str(), per_frame.c_str(),
      o.max_points > 0 ? (", at most " + std::to_string(o.max_points)).c_str() : "",
      lhmap.points.size(), 100.0 * (1.0 - kept), lhmap_mb,
      map_mb > 0 ? 100.0 * (1.0 - lhmap_mb / map_mb) : 0.0, 1e3 * seconds_per_frame);
  if (o.max_points > 0 && lhmap.points.size() < static_cast<size_t>(o.max_points)) {
    std::printf(
        "note: the union holds fewer points than --max-points %d; raise "
        "--points-per-frame to reach it\n",
        o.max_points);
  }
  std::printf("wrote %s and %s.pcd\n", args.out.c_str(), args.out.c_str());
}

void Run(const MakeLHMapArgs& args) {
  Config config = args.config.Load();
  nn::PoseNetOptions network;
  nn::LHMapNetOptions lhmap;
  nn::SampleOptions samples;
  nn::MakeLHMapOptions options;
  options.select = args.select;
  options.points_per_frame = args.points_per_frame;
  options.max_points = args.max_points;
  network = nn::LoadPoseNetOptions(config);  // the preset's defaults, then the keys
  config.Load("lhmap", &lhmap);
  config.Load("samples", &samples);
  config.Load("make_lhmap", &options);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("network", network);
  effective.Store("lhmap", lhmap);
  effective.Store("samples", samples);
  effective.Store("make_lhmap", options);
  if (MaybePrintConfig(args.config, effective)) return;
  if (options.select == "network" && args.model.empty()) {
    throw std::invalid_argument("--model is required with --select network");
  }
  if (args.compact && args.format_version != 3) {
    throw std::invalid_argument("--compact is --format-version 3, not " +
                                std::to_string(args.format_version));
  }
  CheckWritableFolder(args.out);  // before the work (it makes a missing folder)
  // The ground-truth pose, so that the selection does not depend on a random perturbation.
  samples.input_height = network.input_height;
  samples.input_width = network.input_width;
  samples.max_t_m = 0.0;
  samples.max_r_deg = 0.0;
  samples.noise_levels.clear();
  const nn::SequenceSamples data(args.dataset, args.sequence, args.map, samples, args.poses);
  const auto start = std::chrono::steady_clock::now();
  LHMapFile lhmap_file = nn::MakeLHMap(data, args.model, lhmap, network, options, !args.quiet);
  // Version 3 (the default): without the source indices, about half the bytes, its points in
  // another order, which the localizer's result does not depend on (docs/maps.md, "LHMap files").
  if (args.format_version == 3) lhmap_file.source_index.clear();
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  WriteLHMap(args.out, lhmap_file);
  WritePcd(args.out + ".pcd", lhmap_file.points);
  const size_t frames = (data.size() + options.frame_step - 1) / options.frame_step;
  PrintSizes(args, lhmap_file, options, seconds / std::max<size_t>(1, frames));
}
}  // namespace

void RegisterMakeLHMap(CLI::App& app) {
  auto args = std::make_shared<MakeLHMapArgs>();
  CLI::App* sub = app.add_subcommand(
      "make-lhmap",
      "Keep the N hottest map points per frame (LHMap network) or N random visible ones "
      "(--select random, the paper's baseline); write their union as an LHMap file plus a PCD. "
      "--select edges writes an edge layer instead");
  args->config.Register(sub, "network.*, lhmap.*, samples.*, make_lhmap.* keys");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--map", args->map, "Map PCD from build-map (default: built from the scans)");
  sub->add_option(
      "--poses", args->poses,
      "Poses instead of the dataset's poses/XX.txt: KITTI or CMRNet CSV (e.g. refine-poses')");
  sub->add_option("--model", args->model, "LHMap network checkpoint (lhmap train, model lhmap)");
  sub->add_option(
         "--select", args->select,
         "network | random | edges (an edge layer: the visible points on the map's "
         "reflectance edges, for the localizer's edge alignment: evaluate's eval.edge_map)")
      ->capture_default_str();
  sub->add_option("--points-per-frame", args->points_per_frame, "N")->capture_default_str();
  sub->add_option("--max-points", args->max_points,
                  "Cut the union to this many points (a budget; 0: no cut): the hottest summed "
                  "over the frames, a random subset with --select random, the strongest intensity "
                  "steps with --select edges")
      ->capture_default_str();
  sub->add_option("--out", args->out, "LHMap file to write (and OUT.pcd)")->required();
  sub->add_option("--format-version", args->format_version,
                  "3: compact, without each point's index in the voxel map; 2: with it, about "
                  "twice the bytes (docs/maps.md)")
      ->check(CLI::IsMember({2, 3}))
      ->capture_default_str();
  sub->add_flag("--compact", args->compact, "The same as --format-version 3 (the default)");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
