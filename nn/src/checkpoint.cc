#include <sstream>
#include <stdexcept>

#include "lhmap/core/checkpoint_file.h"
#include "lhmap/core/io.h"
#include "lhmap/nn/pose_net.h"

namespace lhmap::nn {
namespace {

constexpr char kCheckpointFormat[] = "lhmap-posenet-v1";

}  // namespace

void SaveModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id, int64_t step,
                          torch::optim::Optimizer* optimizer) {
  torch::serialize::OutputArchive archive;
  torch::serialize::OutputArchive model;
  module.save(model);
  archive.write("model", model);
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive state;
    optimizer->save(state);
    archive.write("optimizer", state);
  }
  std::ostringstream payload;
  archive.save_to(payload);
  WriteCheckpointFile(path, {id.format, id.preset, id.architecture, step}, payload.str());
}

namespace {

std::string FirstLine(const std::string& text) { return text.substr(0, text.find('\n')); }

// Module::load, except that what the archive lacks keeps its value and is listed in `missing`.
void LoadPresent(torch::serialize::InputArchive& archive, torch::nn::Module& module,
                 const std::string& prefix, std::vector<std::string>* missing) {
  for (auto& p : module.named_parameters(/*recurse=*/false)) {
    if (!archive.try_read(p.key(), p.value())) missing->push_back(prefix + p.key());
  }
  for (auto& b : module.named_buffers(/*recurse=*/false)) {
    if (!archive.try_read(b.key(), b.value(), /*is_buffer=*/true)) {
      missing->push_back(prefix + b.key());
    }
  }
  for (const auto& child : module.named_children()) {
    torch::serialize::InputArchive sub;
    if (archive.try_read(child.key(), sub)) {
      LoadPresent(sub, *child.value(), prefix + child.key() + ".", missing);
    } else {
      for (const auto& p : child.value()->named_parameters()) {
        missing->push_back(prefix + child.key() + "." + p.key());
      }
    }
  }
}

int64_t LoadArchive(const std::string& path, torch::nn::Module& module,
                    const CheckpointIdentity& id, bool compare_architecture,
                    torch::optim::Optimizer* optimizer, std::vector<std::string>* missing) {
  // The header and its checksum are checked before LibTorch sees a byte: LibTorch 1.13's archive
  // reader crashes on some damaged archives (tests/fuzz/corpus/checkpoint).
  std::string payload;
  const CheckpointHeader header = ReadCheckpointFile(path, &payload);
  if (header.format != id.format) {
    throw FileError(path + ": not a checkpoint of this network (expected format " + id.format +
                    ", file has " + header.format + ")");
  }
  if (compare_architecture && header.architecture != id.architecture) {
    throw FileError(path + ": checkpoint is preset '" + header.preset + "' (" +
                    header.architecture + "), the network is preset '" + id.preset + "' (" +
                    id.architecture + ")");
  }
  // Module::load replaces each parameter with the stored tensor whatever its shape, so the shapes
  // are compared after loading (they always match when the fingerprints do).
  std::vector<std::pair<std::string, std::vector<int64_t>>> shapes;
  for (const auto& p : module.named_parameters()) {
    shapes.emplace_back(p.key(), p.value().sizes().vec());
  }
  // LibTorch throws c10::Error, torch::jit::ErrorReport and others on archives it cannot read
  // (found by tests/fuzz/fuzz_checkpoint): every one becomes a FileError naming the file.
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(payload.data(), payload.size());
    torch::serialize::InputArchive model;
    archive.read("model", model);
    if (missing != nullptr) {
      LoadPresent(model, module, "", missing);
    } else {
      module.load(model);
    }
    if (optimizer != nullptr) {
      torch::serialize::InputArchive state;
      if (archive.try_read("optimizer", state)) optimizer->load(state);
    }
  } catch (const c10::Error& e) {
    throw FileError(path + ": checkpoint is damaged (" + FirstLine(e.what_without_backtrace()) +
                    ")");
  } catch (const std::exception& e) {
    throw FileError(path + ": checkpoint is damaged (" + FirstLine(e.what()) + ")");
  }
  const auto loaded = module.named_parameters();
  for (const auto& [name, sizes] : shapes) {
    if (missing != nullptr && std::find(missing->begin(), missing->end(), name) != missing->end()) {
      continue;
    }
    const torch::Tensor* p = loaded.find(name);
    if (p == nullptr || p->sizes().vec() != sizes) {
      throw FileError(path + ": parameter " + name +
                      " has another shape in the checkpoint than in the network (architecture " +
                      header.architecture + ")");
    }
  }
  return header.step;
}

}  // namespace

int64_t LoadModuleCheckpoint(const std::string& path, torch::nn::Module& module,
                             const CheckpointIdentity& id, torch::optim::Optimizer* optimizer) {
  return LoadArchive(path, module, id, true, optimizer, nullptr);
}

int64_t LoadModuleWeights(const std::string& path, torch::nn::Module& module,
                          const CheckpointIdentity& id, std::vector<std::string>* missing) {
  return LoadArchive(path, module, id, false, nullptr, missing);
}

CheckpointIdentity PoseNetIdentity(const PoseNetOptions& options) {
  return {kCheckpointFormat, options.preset, options.Fingerprint()};
}

void SaveCheckpoint(const std::string& path, PoseNet& net, int64_t step,
                    torch::optim::Optimizer* optimizer) {
  SaveModuleCheckpoint(path, *net, PoseNetIdentity(net->options()), step, optimizer);
}

int64_t LoadCheckpoint(const std::string& path, PoseNet& net, torch::optim::Optimizer* optimizer) {
  return LoadModuleCheckpoint(path, *net, PoseNetIdentity(net->options()), optimizer);
}

}  // namespace lhmap::nn
