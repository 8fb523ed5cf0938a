// lhmap train --config configs/train/NAME.yaml: trains PoseNet (docs/network.md).
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "lhmap/nn/train.h"

namespace lhmap::cli {
namespace {

struct TrainArgs {
  ConfigArgs config;
  int max_steps = -2;
  double max_minutes = -2.0;
  std::vector<std::string> poses;  // SEQ=FILE
  bool quiet = false;
};

void Run(const TrainArgs& args) {
  Config config = args.config.Load();
  nn::TrainOptions train;
  nn::PoseNetOptions network;
  nn::LHMapNetOptions lhmap;
  nn::LossOptions loss;
  nn::SampleOptions samples;
  nn::TorchRuntimeOptions runtime;
  if (args.max_steps != -2)
    config.ApplyOverride("train.max_steps=" + std::to_string(args.max_steps));
  if (args.max_minutes != -2.0) {
    config.ApplyOverride("train.max_minutes=" + std::to_string(args.max_minutes));
  }
  config.Load("train", &train);
  for (const std::string& item : args.poses) {
    const size_t eq = item.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == item.size()) {
      throw std::invalid_argument("--poses '" + item +
                                  "': expected SEQ=FILE, e.g. 03=data/kitti00/kitti-03.csv");
    }
    train.SetPoses(item.substr(0, eq), item.substr(eq + 1));
  }
  network = nn::LoadPoseNetOptions(config);  // the preset's defaults, then the keys
  config.Load("lhmap", &lhmap);
  config.Load("loss", &loss);
  config.Load("samples", &samples);
  config.Load("torch", &runtime);
  config.RejectUnusedSections();
  Config effective;
  effective.Store("train", train);
  effective.Store("network", network);
  effective.Store("lhmap", lhmap);
  effective.Store("loss", loss);
  effective.Store("samples", samples);
  effective.Store("torch", runtime);
  if (MaybePrintConfig(args.config, effective)) return;
  const nn::TrainResult r = nn::Train(train, network, lhmap, loss, samples, runtime, !args.quiet);
  if (r.steps == r.start_step) {
    // Resumed at the end: no file was touched.
    std::printf("nothing to train: %s is at step %lld, where train.epochs / train.max_steps end\n",
                r.checkpoint.c_str(), static_cast<long long>(r.steps));
    return;
  }
  effective.Save(train.out_dir + "/train.yaml");
  if (r.start_step > 0) {
    std::printf("trained steps %lld to %lld (resumed): loss %.4f -> %.4f\n",
                static_cast<long long>(r.start_step + 1), static_cast<long long>(r.steps),
                r.first_loss, r.last_loss);
  } else {
    std::printf("trained %lld steps: loss %.4f -> %.4f\n", static_cast<long long>(r.steps),
                r.first_loss, r.last_loss);
  }
  for (const nn::ValidationResult& v : r.validation) {
    if (v.frames > 0) {
      std::printf("epoch %d validation: median %.3f m, %.3f deg over %d frames\n", v.epoch,
                  v.median_translation_m, v.median_rotation_deg, v.frames);
    }
  }
  std::printf("wrote %s, %s/log.csv, %s/validation.csv, %s/loss.png\n", r.checkpoint.c_str(),
              train.out_dir.c_str(), train.out_dir.c_str(), train.out_dir.c_str());
}

}  // namespace

void RegisterTrain(CLI::App& app) {
  auto args = std::make_shared<TrainArgs>();
  CLI::App* sub = app.add_subcommand(
      "train",
      "Train the pose-regression network (or, with train.model=lhmap, the LHMap generation "
      "network) on KITTI-format sequences with Adam; checkpoints with resume, validation every "
      "epoch, CSV log and loss plot (docs/network.md)");
  args->config.Register(sub, "configs/train/cpu.yaml keys");
  sub->add_option("--max-steps", args->max_steps, "Stop after this many steps (train.max_steps)");
  sub->add_option("--max-minutes", args->max_minutes, "Stop after this many minutes");
  sub->add_option("--poses", args->poses,
                  "SEQ=FILE: ground-truth poses of training or validation sequence SEQ, a KITTI "
                  "poses file or CMRNet's CSV (train.train_poses / train.val_poses); repeatable");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { Run(*args); });
}

}  // namespace lhmap::cli
