#include "lhmap/nn/runtime.h"

#include <ATen/Context.h>
#include <ATen/Parallel.h>
#include <ATen/core/Tensor.h>
#include <c10/core/Device.h>
#include <dlfcn.h>
#include <torch/csrc/api/include/torch/version.h>

#include <filesystem>
#include <stdexcept>
#include <thread>

#include "lhmap/core/config.h"

namespace lhmap::nn {

void TorchRuntimeOptions::Check() const {
  CheckInRange("num_threads", num_threads, 0, 256);
  CheckOneOf("device", device, {"cpu", "cuda", "auto"});
}

std::string ConfigureTorchRuntime(const TorchRuntimeOptions& options) {
  options.Check();
  const int threads = options.num_threads > 0
                          ? options.num_threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  at::set_num_threads(threads);
  if (options.device == "cpu") return "cpu";
  if (CudaAvailable()) return "cuda";
  if (options.device == "cuda") {
    throw std::invalid_argument("torch.device is 'cuda' but LibTorch sees no CUDA device");
  }
  return "cpu";
}

int TorchNumThreads() { return at::get_num_threads(); }

std::string TorchVersion() { return TORCH_VERSION; }

bool CudaAvailable() { return at::hasCUDA(); }

std::string BlasLibrary() {
  // What the dynamic linker binds LibTorch's undefined sgemm_ to: the first definition in the
  // process's global scope, which RTLD_DEFAULT searches in the same order.
  void* sgemm = dlsym(RTLD_DEFAULT, "sgemm_");
  Dl_info info{};
  if (sgemm == nullptr || dladdr(sgemm, &info) == 0 || info.dli_fname == nullptr) return "";
  std::error_code error;
  const std::filesystem::path resolved = std::filesystem::canonical(info.dli_fname, error);
  return error ? std::string(info.dli_fname) : resolved.string();
}

}  // namespace lhmap::nn
