#include "lhmap/nn/runtime.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace lhmap::nn {
namespace {

TEST(TorchRuntime, SetsThreadsExplicitly) {
  TorchRuntimeOptions o;
  o.num_threads = 2;
  EXPECT_EQ(ConfigureTorchRuntime(o), "cpu");
  EXPECT_EQ(TorchNumThreads(), 2);
  o.num_threads = 1;
  ConfigureTorchRuntime(o);
  EXPECT_EQ(TorchNumThreads(), 1);
  EXPECT_FALSE(TorchVersion().empty());
}

TEST(TorchRuntime, TheSystemBlasServesLibTorch) {
  // Not ATLAS's libf77blas.so.3, which Debian's Ceres links (and which served LibTorch's sgemm_
  // before the build linked libblas.so.3 ahead of it), but the system's alternative: OpenBLAS
  // where libopenblas0-openmp is installed (scripts/install_deps.sh), else ATLAS's libblas.so.3
  // (a link to atlas/libblas.so.3.10.3, which BlasLibrary() resolves).
  const std::string blas = BlasLibrary();
  EXPECT_EQ(std::filesystem::path(blas).filename().string().rfind("libblas.so.3", 0), 0u) << blas;
}

TEST(TorchRuntime, RejectsBadOptions) {
  TorchRuntimeOptions o;
  o.device = "tpu";
  EXPECT_THROW(ConfigureTorchRuntime(o), std::invalid_argument);
  if (!CudaAvailable()) {
    o.device = "cuda";
    EXPECT_THROW(ConfigureTorchRuntime(o), std::invalid_argument);
    o.device = "auto";
    EXPECT_EQ(ConfigureTorchRuntime(o), "cpu");
  }
}

}  // namespace
}  // namespace lhmap::nn
