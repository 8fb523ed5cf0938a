// lhmap simulate --config configs/sim/NAME.yaml --out DIR: KITTI-format driving sequences.
#include <filesystem>
#include <iostream>
#include <memory>

#include "cli_common.h"
#include "lhmap/sim/simulator.h"

namespace lhmap::cli {
namespace {

struct SimulateArgs {
  ConfigArgs config;
  std::string out;
  bool quiet = false;
};

void Run(const SimulateArgs& args) {
  Config config = args.config.Load();
  SimOptions options;
  LoadSimOptions(config, &options);
  config.RejectUnusedSections();
  Config effective;
  StoreSimOptions(options, &effective);
  if (MaybePrintConfig(args.config, effective)) return;
  if (args.out.empty()) throw std::invalid_argument("--out is required");
  std::error_code ec;
  std::filesystem::create_directories(args.out, ec);
  if (ec) throw FileError(args.out + ": cannot create the output folder (" + ec.message() + ")");
  // The effective config travels with the data, so that the sequence can be made again.
  effective.Save(args.out + "/simulation.yaml");
  SimulateDataset(options, args.out, !args.quiet);
  std::cout << "wrote " << options.sequences.size() << " sequence(s) to " << args.out
            << " (KITTI odometry layout; config in " << args.out << "/simulation.yaml)\n";
}

}  // namespace

void RegisterSimulate(CLI::App& app) {
  auto args = std::make_shared<SimulateArgs>();
  CLI::App* sub = app.add_subcommand(
      "simulate",
      "Simulate KITTI-format driving sequences (camera 2 images, Velodyne scans, calib, times, "
      "poses) in a procedural city (docs/simulator.md)");
  args->config.Register(sub, "configs/sim/demo.yaml keys, all optional");
  sub->add_option("--out", args->out, "Dataset root to write sequences/ and poses/ into");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
