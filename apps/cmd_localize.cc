// lhmap localize / lhmap evaluate: the 3-pass localizer on KITTI-format frames
// (docs/localizer.md).
#include <algorithm>
#include <cstdio>
#include <memory>

#include "cli_common.h"
#include "lhmap/core/io.h"
#include "lhmap/core/lhmap_file.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/nn/torch_pose_network.h"
#include "lhmap/pipeline/evaluate.h"
#include "lhmap/pipeline/localizer_config.h"

namespace lhmap::cli {
namespace {

// The localizer's sections (localizer, crop, projection, refiner, edge_alignment) and the
// network's (network, torch).
struct LocalizerConfig {
  pipeline::LocalizerOptions localizer;
  nn::PoseNetOptions network;
  nn::TorchRuntimeOptions runtime;

  void Load(Config& config) {
    network = nn::LoadPoseNetOptions(config);
    pipeline::LoadLocalizerSections(config, &localizer);
    config.Load("torch", &runtime);
  }
  void Store(Config& effective) const {
    pipeline::StoreLocalizerSections(localizer, &effective);
    effective.Store("network", network);
    effective.Store("torch", runtime);
  }
  PoseNetworkSource Networks() const { return nn::TorchPoseNetworks(network, runtime); }
};

struct LocalizeArgs {
  ConfigArgs config;
  std::string dataset, sequence = "00", map, edge_map, poses, out, errors, covariances,
                       perturbations, perturb = "2,10", mode;
  int frame = -1, first = 0, count = -1, step = 1;
  uint64_t seed = 1;
  bool quiet = false;
};

void RunLocalize(const LocalizeArgs& args) {
  Config config = args.config.Load();
  LocalizerConfig lc;
  lc.Load(config);
  if (!args.mode.empty() && !EnumFromString(args.mode, &lc.localizer.mode)) {
    throw std::invalid_argument("--mode must be " + EnumChoices<pipeline::LocalizerMode>() +
                                ", got '" + args.mode + "'");
  }
  config.RejectUnusedSections();
  Config effective;
  lc.Store(effective);
  if (MaybePrintConfig(args.config, effective)) return;
  lc.localizer.Check();
  CheckWritableFolder(args.out);
  if (!args.errors.empty()) CheckWritableFolder(args.errors);
  if (!args.covariances.empty()) CheckWritableFolder(args.covariances);

  const KittiSequence sequence(args.dataset, args.sequence, args.poses);
  std::vector<FramePerturbation> perturbations;
  if (!args.perturbations.empty()) {
    perturbations = ReadPerturbations(args.perturbations);
  } else {
    double max_t = 0, max_r = 0;
    ParsePerturbation(args.perturb, &max_t, &max_r);
    const std::vector<size_t> frames =
        args.frame >= 0 ? std::vector<size_t>{static_cast<size_t>(args.frame)}
                        : SelectFrames(sequence.size(), args.first, args.count, args.step);
    perturbations = SamplePerturbations(frames, args.seed, max_t, max_r);
  }
  pipeline::Localizer localizer(lc.localizer, lc.Networks(), ReadLocalizationMap(args.map),
                                sequence.calibration().Cam2FromVelo());
  if (!args.edge_map.empty()) localizer.SetEdgeMap(ReadEdgeLayer(args.edge_map));
  const std::vector<pipeline::FrameRun> runs =
      pipeline::LocalizeFrames(localizer, sequence, perturbations, "localize", !args.quiet);
  // Nothing could be localized because of the input (no map near any prior): an error, no output.
  const bool input_failed = std::all_of(runs.begin(), runs.end(), [](const pipeline::FrameRun& r) {
    return r.result.status == pipeline::LocalizationStatus::kNoMap ||
           r.result.status == pipeline::LocalizationStatus::kBadPrior;
  });
  if (input_failed) {
    throw std::invalid_argument(args.map + ": no frame could be localized; frame " +
                                std::to_string(runs.front().frame) + ": " +
                                runs.front().result.reason);
  }
  pipeline::WriteEstimatedPoses(args.out, sequence, runs);
  if (!args.errors.empty()) pipeline::WriteErrorsCsv(args.errors, runs);
  if (!args.covariances.empty()) pipeline::WriteCovariancesCsv(args.covariances, runs);
  int ok = 0;
  for (const pipeline::FrameRun& r : runs) ok += r.result.success ? 1 : 0;
  const pipeline::PassStats init = pipeline::ComputePassStats(runs, 0);
  const pipeline::PassStats last = pipeline::ComputePassStats(runs, lc.localizer.passes);
  std::printf(
      "localized %zu frame(s), %d flagged successful (mode %s, %d passes)\n"
      "median error: initial %.3f m / %.3f deg -> %.3f m / %.3f deg\nwrote %s%s%s%s%s\n",
      runs.size(), ok, EnumToString(lc.localizer.mode).c_str(), lc.localizer.passes,
      init.median_t_m, init.median_r_deg, last.median_t_m, last.median_r_deg, args.out.c_str(),
      args.errors.empty() ? "" : ", ", args.errors.c_str(), args.covariances.empty() ? "" : ", ",
      args.covariances.c_str());
  if (runs.size() == 1 && !runs[0].result.success) {
    std::printf("not successful: %s\n", runs[0].result.reason.c_str());
  }
}

struct EvaluateArgs {
  ConfigArgs config;
  std::string perturbations, out_dir;
  bool quiet = false;
};

void RunEvaluate(const EvaluateArgs& args) {
  Config config = args.config.Load();
  pipeline::EvalOptions eval;
  LocalizerConfig lc;
  config.Load("eval", &eval);
  lc.Load(config);
  config.RejectUnusedSections();
  if (!args.perturbations.empty()) eval.perturbations = args.perturbations;
  if (!args.out_dir.empty()) eval.out_dir = args.out_dir;
  Config effective;
  effective.Store("eval", eval);
  lc.Store(effective);
  if (MaybePrintConfig(args.config, effective)) return;
  eval.Check();
  lc.localizer.Check();
  CheckWritableFolder(eval.out_dir + "/report.json");
  const pipeline::EvalReport report =
      pipeline::Evaluate(eval, lc.localizer, lc.Networks(), !args.quiet);
  effective.Save(eval.out_dir + "/eval.yaml");
  std::printf("%s\n%s\n%s%s%s\n\n%s\nwrote %s, %s and %s\n", report.table_markdown.c_str(),
              report.axes_markdown.c_str(), report.timing_markdown.c_str(),
              report.stage_notes.empty() ? "" : "\n", report.stage_notes.c_str(),
              report.covariance_markdown.c_str(), report.report_path.c_str(),
              report.json_path.c_str(), report.perturbations_path.c_str());
}

}  // namespace

void RegisterLocalize(CLI::App& app) {
  auto args = std::make_shared<LocalizeArgs>();
  CLI::App* sub = app.add_subcommand(
      "localize",
      "Localize frames of a KITTI-format sequence in an LHMap from perturbed ground-truth poses "
      "(3 passes: network flow + heat + MLP pose, Ceres); writes KITTI poses and an error CSV");
  args->config.Register(sub,
                        "configs/localize.yaml keys: localizer, crop, projection, refiner, "
                        "edge_alignment, network, torch");
  sub->add_option("--dataset", args->dataset, "KITTI dataset root")->required();
  sub->add_option("--sequence,-s", args->sequence, "Sequence name")->capture_default_str();
  sub->add_option("--map", args->map, "LHMap file (.lhmap) or map PCD")->required();
  sub->add_option("--edge-map", args->edge_map,
                  "The edge alignment's points instead of the map's: an edge layer (make-lhmap "
                  "--select edges) or a map PCD");
  sub->add_option("--poses", args->poses,
                  "Ground truth instead of the dataset's poses/XX.txt: KITTI or CMRNet CSV");
  sub->add_option("--frame", args->frame, "One frame (default: --first/--count/--step)");
  sub->add_option("--first", args->first, "First frame")->capture_default_str();
  sub->add_option("--count", args->count, "Number of frames (-1: to the end)")
      ->capture_default_str();
  sub->add_option("--step", args->step, "Frame step")->capture_default_str();
  sub->add_option("--perturb", args->perturb, "Initial pose: ground truth perturbed by T_M,R_DEG")
      ->capture_default_str();
  sub->add_option("--seed", args->seed, "Seed of the perturbations")->capture_default_str();
  sub->add_option("--perturbations", args->perturbations,
                  "Perturbation file (lhmap evaluate writes one) instead of --perturb");
  sub->add_option("--mode", args->mode, "mlp | ceres | hybrid (default: localizer.mode)");
  sub->add_option("--out", args->out, "Estimated poses to write (KITTI poses format)")->required();
  sub->add_option("--errors", args->errors, "Per-frame, per-pass error CSV to write");
  sub->add_option("--covariances", args->covariances,
                  "Per-frame CSV to write: status, success flag, NEES and the 6x6 covariance "
                  "(docs/localizer.md)");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { RunLocalize(*args); });
}

void RegisterEvaluate(CLI::App& app) {
  auto args = std::make_shared<EvaluateArgs>();
  CLI::App* sub = app.add_subcommand(
      "evaluate",
      "The paper's protocol on a KITTI-format sequence: seeded perturbations, 3 passes, hybrid and "
      "MLP-only, per-iteration errors and failure rates, stage timings; Markdown/HTML report with "
      "CDF plots and overlays, and JSON");
  args->config.Register(sub,
                        "configs/eval/demo.yaml keys: eval, localizer, crop, projection, "
                        "refiner, edge_alignment, network, torch");
  sub->add_option("--perturbations", args->perturbations,
                  "Reuse this perturbation file (eval.perturbations)");
  sub->add_option("--out-dir", args->out_dir, "Output folder (eval.out_dir)");
  sub->add_flag("--quiet", args->quiet, "No progress bar");
  sub->callback([args] { RunEvaluate(*args); });
}

}  // namespace lhmap::cli
