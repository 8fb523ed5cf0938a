#include "lhmap/nn/train.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <thread>

#include "lhmap/core/config.h"
#include "lhmap/core/image_io.h"
#include "lhmap/core/io.h"
#include "lhmap/core/progress.h"
#include "lhmap/nn/tensor_image.h"

namespace lhmap::nn {
namespace {

// A per-sample seed from the run's seed, the step and the slot in the batch.
uint64_t SampleSeed(int64_t seed, int64_t step, int64_t slot) {
  uint64_t x = static_cast<uint64_t>(seed) * 0x9E3779B97F4A7C15ull ^
               static_cast<uint64_t>(step) * 0xBF58476D1CE4E5B9ull ^
               static_cast<uint64_t>(slot + 1) * 0x94D049BB133111EBull;
  x ^= x >> 31;
  return x;
}

struct Batch {
  torch::Tensor rgb, depth, flow, mask, q_gt, t_gt;
  torch::Tensor gt_depth, both_visible, gt_to_init;  // LHMap network only
  std::vector<TrainingSample> samples;
};

Batch MakeBatch(std::vector<TrainingSample> samples, const torch::Device& device) {
  Batch b;
  std::vector<torch::Tensor> rgb, depth, flow, mask, q, t;
  for (const TrainingSample& s : samples) {
    rgb.push_back(ImageToChw(s.rgb));
    depth.push_back(ImageToChw(s.depth));
    flow.push_back(ImageToChw(s.flow));
    mask.push_back(ImageToChw(s.flow_mask));
    const Eigen::Quaterniond& r = s.correction.rotation;
    q.push_back(torch::tensor({static_cast<float>(r.w()), static_cast<float>(r.x()),
                               static_cast<float>(r.y()), static_cast<float>(r.z())}));
    const Eigen::Vector3d& tr = s.correction.translation;
    t.push_back(torch::tensor(
        {static_cast<float>(tr.x()), static_cast<float>(tr.y()), static_cast<float>(tr.z())}));
  }
  b.rgb = torch::stack(rgb).to(device);
  b.depth = torch::stack(depth).to(device);
  b.flow = torch::stack(flow).to(device);
  b.mask = torch::stack(mask).to(device);
  b.q_gt = torch::stack(q).to(device);
  b.t_gt = torch::stack(t).to(device);
  b.samples = std::move(samples);
  return b;
}

Batch MakeMappingBatch(std::vector<MappingSample> mapping, const torch::Device& device) {
  std::vector<TrainingSample> base;
  std::vector<torch::Tensor> gt, both, to_init;
  for (const MappingSample& m : mapping) {
    base.push_back(m.base);
    gt.push_back(ImageToChw(m.gt_depth));
    both.push_back(ImageToChw(m.both_visible));
    to_init.push_back(ImageToChw(m.gt_to_init));
  }
  Batch b = MakeBatch(std::move(base), device);
  b.gt_depth = torch::stack(gt).to(device);
  b.both_visible = torch::stack(both).to(device);
  b.gt_to_init = torch::stack(to_init).to(device);
  return b;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Whether the parameter named `key` belongs to the module `module` (names as in checkpoints,
// e.g. "match_rgb16" holds "match_rgb16.0.weight").
bool InModule(const std::string& key, const std::string& module) {
  return key.rfind(module + ".", 0) == 0;
}

struct LogRow {
  int64_t step;
  int epoch;
  double loss, l_t, l_q, epe, seconds, match, fine_match, coarse_match;
};

// Parses one CSV file that WriteLog wrote into rows of doubles keyed by its header's column
// names; a column the header lacks (an older log) reads as 0. Throws FileError naming the file and
// line for a row that does not parse.
std::vector<std::vector<double>> ReadCsvColumns(const std::string& file,
                                                const std::vector<std::string>& columns) {
  const std::vector<std::string> lines = SplitLines(ReadTextFile(file));
  if (lines.empty()) return {};
  std::vector<std::string> header;
  std::stringstream hs(lines[0]);
  for (std::string name; std::getline(hs, name, ',');) header.push_back(name);
  std::vector<int> at;
  for (const std::string& c : columns) {
    const auto it = std::find(header.begin(), header.end(), c);
    at.push_back(it == header.end() ? -1 : static_cast<int>(it - header.begin()));
  }
  std::vector<std::vector<double>> out;
  for (size_t l = 1; l < lines.size(); ++l) {
    if (lines[l].empty()) continue;
    std::vector<double> fields;
    if (!ParseCommaSeparatedNumbers(lines[l], &fields) || fields.size() != header.size()) {
      throw FileError(file + ":" + std::to_string(l + 1) + ": expected " +
                      std::to_string(header.size()) +
                      " comma-separated numbers as in the header (move the file aside to resume "
                      "without the earlier history)");
    }
    std::vector<double> row;
    for (int k : at) row.push_back(k < 0 ? 0.0 : fields[k]);
    out.push_back(std::move(row));
  }
  return out;
}

// The earlier run's log rows up to the resumed step and its validations of the epochs before the
// resumed one (that epoch is validated again when it ends), so that a resumed run's files hold the
// whole history.
void ReadEarlierLog(const std::string& dir, int64_t step, int epoch, std::vector<LogRow>* rows,
                    std::vector<ValidationResult>* validation) {
  if (std::filesystem::exists(dir + "/log.csv")) {
    for (const auto& r : ReadCsvColumns(
             dir + "/log.csv", {"step", "epoch", "loss", "l_t", "l_q", "flow_epe_px", "seconds",
                                "match_loss", "fine_match_loss", "coarse_match_loss"})) {
      if (static_cast<int64_t>(r[0]) > step) continue;
      rows->push_back({static_cast<int64_t>(r[0]), static_cast<int>(r[1]), r[2], r[3], r[4], r[5],
                       r[6], r[7], r[8], r[9]});
    }
  }
  if (std::filesystem::exists(dir + "/validation.csv")) {
    for (const auto& r :
         ReadCsvColumns(dir + "/validation.csv",
                        {"epoch", "frames", "median_translation_m", "median_rotation_deg"})) {
      if (static_cast<int>(r[0]) >= epoch) continue;
      ValidationResult v;
      v.epoch = static_cast<int>(r[0]);
      v.frames = static_cast<int>(r[1]);
      v.median_translation_m = r[2];
      v.median_rotation_deg = r[3];
      validation->push_back(v);
    }
  }
}

void WriteLog(const std::string& path, const std::vector<LogRow>& rows,
              const std::vector<ValidationResult>& validation) {
  std::string csv =
      "step,epoch,loss,l_t,l_q,flow_epe_px,seconds,match_loss,fine_match_loss,coarse_match_loss\n";
  char buf[256];
  for (const LogRow& r : rows) {
    std::snprintf(buf, sizeof(buf), "%lld,%d,%.6f,%.6f,%.6f,%.6f,%.2f,%.6f,%.6f,%.6f\n",
                  static_cast<long long>(r.step), r.epoch, r.loss, r.l_t, r.l_q, r.epe, r.seconds,
                  r.match, r.fine_match, r.coarse_match);
    csv += buf;
  }
  WriteTextFileAtomically(path + "/log.csv", csv);
  std::string val = "epoch,frames,median_translation_m,median_rotation_deg\n";
  for (const ValidationResult& v : validation) {
    std::snprintf(buf, sizeof(buf), "%d,%d,%.6f,%.6f\n", v.epoch, v.frames, v.median_translation_m,
                  v.median_rotation_deg);
    val += buf;
  }
  WriteTextFileAtomically(path + "/validation.csv", val);
  // The loss curve as a PNG.
  cv::Mat plot(320, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  if (rows.size() >= 2) {
    double hi = 0.0, lo = 1e300;
    for (const LogRow& r : rows) {
      hi = std::max(hi, r.loss);
      lo = std::min(lo, r.loss);
    }
    const double span = std::max(1e-9, hi - lo);
    auto at = [&](size_t k) {
      return cv::Point(40 + static_cast<int>(590.0 * k / (rows.size() - 1)),
                       290 - static_cast<int>(260.0 * (rows[k].loss - lo) / span));
    };
    for (size_t k = 1; k < rows.size(); ++k) cv::line(plot, at(k - 1), at(k), {200, 80, 20}, 1);
    std::snprintf(buf, sizeof(buf), "loss %.3f .. %.3f over %lld steps", lo, hi,
                  static_cast<long long>(rows.back().step));
    cv::putText(plot, buf, {45, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1);
  }
  WritePng(path + "/loss.png", plot);
}

}  // namespace

void TrainOptions::Check() const {
  CheckOneOf("model", model, {"posenet", "lhmap"});
  if (dataset.empty()) throw std::invalid_argument("dataset must name a KITTI-format root");
  if (train_sequences.empty()) throw std::invalid_argument("train_sequences must not be empty");
  if (!train_maps.empty() && train_maps.size() != train_sequences.size()) {
    throw std::invalid_argument("train_maps must be empty or have one PCD per training sequence");
  }
  if (!train_poses.empty() && train_poses.size() != train_sequences.size()) {
    throw std::invalid_argument(
        "train_poses must be empty or have one pose file (or \"\") per training sequence");
  }
  CheckInRange("val_frames", val_frames, 0, 1e6);
  CheckInRange("batch_size", batch_size, 1, 1024);
  CheckPositive("learning_rate", learning_rate);
  if (final_learning_rate != -1.0) {
    CheckInRange("final_learning_rate", final_learning_rate, 0.0, learning_rate);
    if (max_steps <= 0) {
      throw std::invalid_argument(
          "final_learning_rate needs max_steps > 0 (the step the decay ends at)");
    }
  }
  CheckInRange("weight_decay", weight_decay, 0.0, 1.0);
  CheckInRange("epochs", epochs, 1, 1e6);
  CheckInRange("max_steps", max_steps, -1, 1e9);
  CheckInRange("workers", workers, 1, 64);
  CheckInRange("val_seed", static_cast<double>(val_seed), -1.0, 9.0e15);
  if (out_dir.empty()) throw std::invalid_argument("out_dir must not be empty");
  if (!init_zero.empty() && init_from.empty()) {
    throw std::invalid_argument("init_zero needs init_from");
  }
  if (!freeze.empty() && !train_only.empty()) {
    throw std::invalid_argument(
        "freeze and train_only cannot both be set (one is the other's "
        "complement)");
  }
  if (!init_localization_from.empty() && model != "lhmap") {
    throw std::invalid_argument("init_localization_from needs model lhmap");
  }
}

void TrainOptions::SetPoses(const std::string& sequence, const std::string& file) {
  bool used = false;
  for (size_t k = 0; k < train_sequences.size(); ++k) {
    if (train_sequences[k] != sequence) continue;
    train_poses.resize(train_sequences.size());
    train_poses[k] = file;
    used = true;
  }
  if (sequence == val_sequence) {
    val_poses = file;
    used = true;
  }
  if (!used) {
    throw std::invalid_argument("--poses " + sequence + "=" + file + ": sequence " + sequence +
                                " is neither a training sequence nor the validation sequence");
  }
}

double TrainOptions::LearningRateAt(int64_t step) const {
  if (final_learning_rate < 0.0 || max_steps <= 0) return learning_rate;
  const double progress = std::clamp(static_cast<double>(step) / max_steps, 0.0, 1.0);
  return final_learning_rate +
         0.5 * (learning_rate - final_learning_rate) * (1.0 + std::cos(M_PI * progress));
}

TrainResult Train(const TrainOptions& o, const PoseNetOptions& network,
                  const LHMapNetOptions& lhmap, const LossOptions& loss_options,
                  const SampleOptions& sample_options, const TorchRuntimeOptions& runtime,
                  bool progress) {
  o.Check();
  loss_options.Check();
  const torch::Device device(ConfigureTorchRuntime(runtime) == "cuda" ? torch::kCUDA : torch::kCPU);
  SampleOptions samples = sample_options;
  samples.input_height = network.input_height;
  samples.input_width = network.input_width;
  std::error_code ec;
  std::filesystem::create_directories(o.out_dir, ec);
  if (ec) throw FileError(o.out_dir + ": cannot create the output folder (" + ec.message() + ")");

  std::vector<std::unique_ptr<SequenceSamples>> train;
  std::vector<std::pair<size_t, size_t>> items;  // (sequence, frame)
  for (size_t k = 0; k < o.train_sequences.size(); ++k) {
    train.push_back(std::make_unique<SequenceSamples>(
        o.dataset, o.train_sequences[k], o.train_maps.empty() ? "" : o.train_maps[k], samples,
        o.train_poses.empty() ? "" : o.train_poses[k]));
    for (size_t f = 0; f < train.back()->size(); ++f) items.emplace_back(k, f);
  }
  std::unique_ptr<SequenceSamples> val;
  if (!o.val_sequence.empty() && o.val_frames > 0) {
    val = std::make_unique<SequenceSamples>(o.dataset, o.val_sequence, o.val_map, samples,
                                            o.val_poses);
  }

  torch::manual_seed(static_cast<uint64_t>(o.seed));
  const bool mapping = o.model == "lhmap";
  PoseNet net{nullptr};
  LHMapNet lhmap_net{nullptr};
  if (mapping) {
    lhmap_net = LHMapNet(lhmap, network);
  } else {
    net = PoseNet(network);
  }
  torch::nn::Module& module =
      mapping ? static_cast<torch::nn::Module&>(*lhmap_net) : static_cast<torch::nn::Module&>(*net);
  const CheckpointIdentity identity =
      mapping ? LHMapNetIdentity(lhmap, network) : PoseNetIdentity(network);
  module.to(device);
  // train_only: the named modules' parameters alone are optimised; the rest is frozen.
  std::vector<torch::Tensor> trained;
  const auto parameters = module.named_parameters();
  for (const auto& [key, names] :
       {std::pair{"train_only", &o.train_only}, std::pair{"freeze", &o.freeze}}) {
    for (const std::string& name : *names) {
      if (std::none_of(parameters.begin(), parameters.end(),
                       [&](const auto& p) { return InModule(p.key(), name); })) {
        throw std::invalid_argument(std::string("train.") + key + ": the network has no module '" +
                                    name + "'");
      }
    }
  }
  const auto in_any = [](const std::vector<std::string>& names, const std::string& key) {
    return std::any_of(names.begin(), names.end(),
                       [&](const std::string& name) { return InModule(key, name); });
  };
  for (auto& p : module.named_parameters()) {
    const bool kept =
        (o.train_only.empty() || in_any(o.train_only, p.key())) && !in_any(o.freeze, p.key());
    p.value().set_requires_grad(kept);
    if (kept) trained.push_back(p.value());
  }
  torch::optim::Adam adam(trained,
                          torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
  const std::string checkpoint = o.out_dir + "/checkpoint.ckpt";
  TrainResult result;
  result.checkpoint = checkpoint;
  int64_t step = 0;
  if (o.resume && std::filesystem::exists(checkpoint)) {
    step = LoadModuleCheckpoint(checkpoint, module, identity, &adam);
    // The config's weight decay applies to the resumed run, and its learning rate is set before
    // every step (below), so that a run may go on at another rate. LibTorch 1.13 restores only
    // the moments, not the saved options; setting them keeps that true should a later LibTorch
    // restore them (as PyTorch's load_state_dict).
    for (auto& group : adam.param_groups()) {
      static_cast<torch::optim::AdamOptions&>(group.options()).weight_decay(o.weight_decay);
    }
  } else if (!o.init_from.empty() || !o.init_localization_from.empty()) {
    std::vector<std::string> missing;
    if (!o.init_from.empty()) LoadModuleWeights(o.init_from, module, identity, &missing);
    if (!o.init_localization_from.empty()) {  // its weights replace init_from's there
      std::vector<std::string> missing_there;
      LoadModuleWeights(o.init_localization_from, *lhmap_net->localization(),
                        PoseNetIdentity(network), &missing_there);
      missing.erase(
          std::remove_if(missing.begin(), missing.end(),
                         [](const std::string& n) { return InModule(n, "localization"); }),
          missing.end());
      for (const std::string& name : missing_there) missing.push_back("localization." + name);
    }
    if (progress && !missing.empty()) {
      std::string names;
      for (const std::string& name : missing) names += " " + name;
      std::fprintf(stderr,
                   "initial weights: %zu parameters no checkpoint holds keep their initial "
                   "values:%s\n",
                   missing.size(), names.c_str());
    }
    torch::NoGradGuard no_grad;
    for (const std::string& name : o.init_zero) {
      bool found = false;
      for (auto& p : module.named_parameters()) {
        if (InModule(p.key(), name)) {
          p.value().zero_();
          found = true;
        }
      }
      if (!found) {
        throw std::invalid_argument("train.init_zero: the network has no module '" + name + "'");
      }
    }
  }

  const int64_t per_epoch = std::max<int64_t>(1, static_cast<int64_t>(items.size()) / o.batch_size);
  const int64_t total = o.max_steps >= 0 ? std::min<int64_t>(o.max_steps, per_epoch * o.epochs)
                                         : per_epoch * o.epochs;
  const auto start = std::chrono::steady_clock::now();
  auto minutes = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / 60.0;
  };
  const int64_t resumed_at = step;
  result.start_step = step;
  int epoch = static_cast<int>(step / per_epoch);
  std::vector<LogRow> rows;
  if (step > 0) ReadEarlierLog(o.out_dir, step, epoch, &rows, &result.validation);
  // log.csv's seconds count on from the earlier runs' training time.
  const double earlier_seconds = rows.empty() ? 0.0 : rows.back().seconds;
  ProgressBar bar("train", static_cast<size_t>(total), progress, static_cast<size_t>(step));

  // Builds the batch of `step` in worker threads; every sample draws from its own seeded stream,
  // so batches do not depend on the number of workers.
  auto build_batch = [&](int64_t in_epoch, int64_t at_step, const std::vector<size_t>& order,
                         bool augment) {
    std::vector<TrainingSample> out(mapping ? 0 : o.batch_size);
    std::vector<MappingSample> out_mapping(mapping ? o.batch_size : 0);
    std::vector<std::thread> pool;
    for (int wkr = 0; wkr < o.workers; ++wkr) {
      pool.emplace_back([&, wkr] {
        for (int k = wkr; k < o.batch_size; k += o.workers) {
          const auto& [seq, frame] = items[order[(in_epoch * o.batch_size + k) % order.size()]];
          std::mt19937_64 rng(SampleSeed(o.seed, at_step, k));
          if (mapping) {
            out_mapping[k] = train[seq]->BuildMapping(frame, rng);
          } else {
            out[k] = train[seq]->Build(frame, rng, augment);
          }
        }
      });
    }
    for (auto& th : pool) th.join();
    return mapping ? MakeMappingBatch(std::move(out_mapping), device)
                   : MakeBatch(std::move(out), device);
  };

  while (step < total && (o.max_minutes < 0 || minutes() < o.max_minutes)) {
    // Seeded shuffle of this epoch's order.
    std::vector<size_t> order(items.size());
    std::iota(order.begin(), order.end(), 0);
    std::mt19937_64 shuffle_rng(static_cast<uint64_t>(o.seed) * 1000003u + epoch);
    std::shuffle(order.begin(), order.end(), shuffle_rng);
    module.train();
    for (int64_t in_epoch = step % per_epoch; in_epoch < per_epoch && step < total; ++in_epoch) {
      if (o.max_minutes >= 0 && minutes() >= o.max_minutes) break;
      const Batch batch = build_batch(in_epoch, step, order, true);
      for (auto& group : adam.param_groups()) {
        static_cast<torch::optim::AdamOptions&>(group.options()).lr(o.LearningRateAt(step));
      }
      adam.zero_grad();
      torch::Tensor loss, l_t, l_q, epe, match = torch::zeros({}), fine_match = torch::zeros({}),
                                         coarse_match = torch::zeros({});
      if (mapping) {
        // Eq. LOSS_1 over both stages; L_t, L_q and the EPE logged for the final pose.
        const LHMapNetOutput out = lhmap_net->forward(batch.rgb, batch.depth, batch.gt_depth,
                                                      batch.both_visible, batch.gt_to_init);
        loss = LHMapLoss(out, batch.q_gt, batch.t_gt, loss_options);
        if (loss_options.heat_target_weight > 0.0) {
          // The heat's per-point target: the localizer's flow on the whole perturbed depth.
          torch::Tensor full_flow;
          {
            torch::NoGradGuard no_grad;
            full_flow = lhmap_net->localization()->forward(batch.rgb, batch.depth).flow_px;
          }
          loss = loss + loss_options.heat_target_weight *
                            HeatFlowTargetLoss(out.score, full_flow, batch.flow, batch.mask,
                                               batch.both_visible, batch.gt_to_init,
                                               loss_options.heat_target_scale_px);
        }
        l_t = TranslationLoss(out.stage2.translation, batch.t_gt);
        l_q = QuaternionAngleLoss(out.stage2.rotation_wxyz, batch.q_gt);
        epe = MaskedFlowEpe(out.stage2.flow_px, batch.flow, batch.mask);
      } else {
        const PoseNetOutput out = net->forward(batch.rgb, batch.depth);
        l_t = TranslationLoss(out.translation, batch.t_gt);
        l_q = QuaternionAngleLoss(out.rotation_wxyz, batch.q_gt);
        epe = MaskedFlowEpe(out.flow_px, batch.flow, batch.mask);
        loss = loss_options.learned_weights ? LearnedWeightLoss(l_t, l_q, out.w_x, out.w_q)
                                            : l_t + loss_options.lambda * l_q;
        loss = loss + loss_options.flow_weight * epe;
        if (!out.coarse_flow_px.empty() && loss_options.coarse_flow_weight > 0.0) {
          loss = loss + loss_options.coarse_flow_weight *
                            CoarseFlowEpe(out.coarse_flow_px, batch.flow, batch.mask);
        }
        if (out.match_logits.defined()) {
          match = MatchLoss(out.match_logits, batch.flow, batch.mask, network.match_displacement);
          loss = loss + loss_options.match_weight * match;
        }
        if (out.fine_match_logits.defined()) {
          fine_match = MatchLoss(out.fine_match_logits, batch.flow, batch.mask,
                                 network.match_refine_displacement, out.fine_base_px);
          loss = loss + loss_options.match_weight * fine_match;
        }
        if (out.coarse_match_logits.defined()) {
          coarse_match = MatchLoss(out.coarse_match_logits, batch.flow, batch.mask,
                                   network.match_coarse_displacement);
          loss = loss + loss_options.match_weight * coarse_match;
        }
      }
      loss.backward();
      adam.step();
      ++step;
      rows.push_back({step, epoch, loss.item<double>(), l_t.item<double>(), l_q.item<double>(),
                      epe.item<double>(), earlier_seconds + minutes() * 60.0, match.item<double>(),
                      fine_match.item<double>(), coarse_match.item<double>()});
      if (step == resumed_at + 1) result.first_loss = rows.back().loss;  // this run's first
      result.last_loss = rows.back().loss;
      char detail[64];
      std::snprintf(detail, sizeof(detail), "loss %.4f", rows.back().loss);
      bar.Update(static_cast<size_t>(step), detail);
    }
    // Validation: fixed, seeded perturbations of evenly spread frames, no augmentation.
    ValidationResult v;
    v.epoch = epoch;
    if (val) {
      const int64_t val_seed = o.val_seed >= 0 ? o.val_seed : int64_t{o.seed} + 7919;
      torch::NoGradGuard no_grad;
      module.eval();
      std::vector<double> t_err, r_err;
      const size_t n = std::min<size_t>(o.val_frames, val->size());
      for (size_t k = 0; k < n; ++k) {
        const size_t frame = k * val->size() / n;
        std::mt19937_64 rng(SampleSeed(val_seed, static_cast<int64_t>(frame), 0));
        PoseNetOutput out;
        Batch b;
        if (mapping) {
          std::vector<MappingSample> one = {val->BuildMapping(frame, rng)};
          b = MakeMappingBatch(std::move(one), device);
          out = lhmap_net->forward(b.rgb, b.depth, b.gt_depth, b.both_visible, b.gt_to_init).stage2;
        } else {
          std::vector<TrainingSample> one = {val->Build(frame, rng, false)};
          b = MakeBatch(std::move(one), device);
          out = net->forward(b.rgb, b.depth);
        }
        const Rigid3d estimate = PredictedCorrection(out, 0) * b.samples[0].init_cam_from_map;
        const PoseError e = ComputePoseError(estimate, b.samples[0].gt_cam_from_map);
        t_err.push_back(e.translation_m);
        r_err.push_back(e.rotation_deg);
      }
      v.frames = static_cast<int>(n);
      v.median_translation_m = Median(t_err);
      v.median_rotation_deg = Median(r_err);
      if (progress) {
        std::fprintf(stderr, "epoch %d: validation on %s, %d frames: median %.3f m, %.3f deg\n",
                     epoch, o.val_sequence.c_str(), v.frames, v.median_translation_m,
                     v.median_rotation_deg);
      }
    }
    result.validation.push_back(v);
    SaveModuleCheckpoint(checkpoint, module, identity, step, &adam);
    // The weights alone (no optimizer state): what gets shipped under models/.
    SaveModuleCheckpoint(o.out_dir + "/model.ckpt", module, identity, step, nullptr);
    WriteLog(o.out_dir, rows, result.validation);
    ++epoch;
  }
  bar.Finish();
  result.steps = step;
  return result;
}

}  // namespace lhmap::nn
