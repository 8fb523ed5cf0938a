// LibTorch runtime set-up for lhmap's networks. LibTorch defaults to one intra-op thread on this
// project's machines, so every entry point that runs a network sets the thread count explicitly.
#pragma once

#include <string>

namespace lhmap::nn {

struct TorchRuntimeOptions {
  int num_threads = 2;         // intra-op threads (0: one per hardware core)
  std::string device = "cpu";  // cpu | cuda | auto (cuda when available)

  template <typename Visitor>
  void VisitFields(Visitor& v) {
    v("num_threads", num_threads);
    v("device", device);
  }
  void Check() const;
};

/// Applies the thread count and returns the device the networks run on ("cpu" or "cuda").
/// Throws std::invalid_argument when "cuda" is asked for and no CUDA device exists.
std::string ConfigureTorchRuntime(const TorchRuntimeOptions& options);

/// Intra-op threads LibTorch uses now.
int TorchNumThreads();
/// LibTorch's version string, e.g. "1.13.1".
std::string TorchVersion();
bool CudaAvailable();
/// The file of the library that serves `sgemm_` (LibTorch's convolutions and linear layers) in
/// this process, symlinks resolved, e.g. /usr/lib/x86_64-linux-gnu/openblas-openmp/libblas.so.3;
/// "" when no library defines it. The build links the system's libblas.so.3 ahead of the ATLAS
/// that Debian's Ceres brings (cmake/LhmapDependencies.cmake).
std::string BlasLibrary();

}  // namespace lhmap::nn
