#include "lhmap/nn/runtime.h"

#include <gtest/gtest.h>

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
