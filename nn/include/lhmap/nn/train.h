// Training PoseNet (`lhmap train`, docs/network.md "Training").
#pragma once

#include <string>
#include <vector>

#include "lhmap/nn/lhmap_net.h"
#include "lhmap/nn/losses.h"
#include "lhmap/nn/pose_net.h"
#include "lhmap/nn/runtime.h"
#include "lhmap/nn/training_data.h"

namespace lhmap::nn {

struct TrainOptions {
  std::string model = "posenet";  // posenet | lhmap (the LHMap generation network)
  std::string dataset;            // KITTI-format root
  std::vector<std::string> train_sequences = {"03", "05", "06", "07", "08", "09"};
  std::vector<std::string> train_maps;  // PCDs per training sequence; empty: build
  // Ground-truth pose files per training sequence, KITTI poses or CMRNet's CSV
  // (docs/conventions.md, "Pose files"); empty (or "" for one): the dataset's poses/XX.txt.
  std::vector<std::string> train_poses;
  std::string val_sequence = "00";  // "" for none
  std::string val_map;
  std::string val_poses;  // as train_poses, for the validation sequence
  int val_frames = 50;    // evenly spread validation frames
  int batch_size = 8;
  double learning_rate = 1e-4;  // Adam, constant (as the authors' runs) unless decayed
  // >= 0: the learning rate decays along a half cosine from learning_rate at step 0 to this at
  // max_steps (which must then be set); -1: constant.
  double final_learning_rate = -1.0;
  double weight_decay = 5e-6;
  int epochs = 10;
  int max_steps = -1;  // stop early (-1: no limit)
  double max_minutes = -1.0;
  int workers = 2;  // sample-building threads
  int seed = 1;
  // Seed of the validation perturbations; -1: seed + 7919 (so they change with the sample seed).
  // Set it to compare validation medians across runs of different seeds.
  int64_t val_seed = -1;
  std::string out_dir = "out/train";  // checkpoint.ckpt, model.ckpt, log.csv, loss.png
  bool resume = false;
  // Initial weights (a fine-tune): a checkpoint of the same network kind, of any architecture
  // fingerprint (e.g. another flow_decoder), whose parameters have the network's shapes; those
  // it does not hold (modules the network adds) keep their initialisation and are listed on
  // stderr. Its step and optimizer state are not used. Ignored when resuming from out_dir's
  // checkpoint.
  std::string init_from;
  // Modules whose parameters are set to zero after init_from's weights are loaded (names as in
  // the checkpoint, e.g. predict_flow6): heads whose output means something else in the new
  // network start from a zero output instead of a wrong one.
  std::vector<std::string> init_zero;
  // Modules (names as in the checkpoint, e.g. match_rgb16) whose parameters alone are trained; the
  // others stay as they are (empty: all are trained). A head added to trained weights learns
  // without changing what the rest of the network gives.
  std::vector<std::string> train_only;
  // Modules (names as in the checkpoint) whose parameters are not trained: the complement of
  // train_only (which must then be empty), e.g. [localization] for the LHMap network.
  std::vector<std::string> freeze;
  // model lhmap: a PoseNet checkpoint (posenet kind, the network section's architecture) whose
  // weights the LHMap network's localization stage starts from, so that the heat learns against
  // the localizer it will serve. Ignored when resuming from out_dir's checkpoint.
  std::string init_localization_from;

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("model", model);
    v("dataset", dataset);
    v("train_sequences", train_sequences);
    v("train_maps", train_maps);
    v("train_poses", train_poses);
    v("val_sequence", val_sequence);
    v("val_map", val_map);
    v("val_poses", val_poses);
    v("val_frames", val_frames);
    v("batch_size", batch_size);
    v("learning_rate", learning_rate);
    v("final_learning_rate", final_learning_rate);
    v("weight_decay", weight_decay);
    v("epochs", epochs);
    v("max_steps", max_steps);
    v("max_minutes", max_minutes);
    v("workers", workers);
    v("seed", seed);
    v("val_seed", val_seed);
    v("out_dir", out_dir);
    v("resume", resume);
    v("init_from", init_from);
    v("init_zero", init_zero);
    v("train_only", train_only);
    v("freeze", freeze);
    v("init_localization_from", init_localization_from);
  }
  void Check() const;
  // Sets the pose file of the training or validation sequence `sequence` (the CLI's
  // `--poses SEQ=FILE`); throws std::invalid_argument when neither is `sequence`.
  void SetPoses(const std::string& sequence, const std::string& file);
  // The learning rate of the step that starts at `step` (steps done before it).
  double LearningRateAt(int64_t step) const;
};

struct ValidationResult {
  int epoch = 0;
  double median_translation_m = 0.0, median_rotation_deg = 0.0;
  int frames = 0;
};

struct TrainResult {
  int64_t steps = 0;                         // the step reached
  int64_t start_step = 0;                    // the checkpoint's step when resuming (0 otherwise)
  double first_loss = 0.0, last_loss = 0.0;  // this run's first and last (0 when it ran no step)
  std::vector<ValidationResult> validation;  // one per epoch, earlier runs' ones included on resume
  std::string checkpoint;
};

/// Trains PoseNet (or, with train.model = lhmap, the LHMap generation network around a PoseNet of
/// `network`) with Adam on samples from the training sequences, validating every epoch on the
/// held-out sequence (the final pose), writing out_dir/{checkpoint.ckpt, model.ckpt, log.csv,
/// validation.csv, loss.png} (atomically) and resuming from the checkpoint when asked.
TrainResult Train(const TrainOptions& train, const PoseNetOptions& network,
                  const LHMapNetOptions& lhmap, const LossOptions& loss,
                  const SampleOptions& samples, const TorchRuntimeOptions& runtime, bool progress);

}  // namespace lhmap::nn
