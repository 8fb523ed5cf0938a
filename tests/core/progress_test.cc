// The progress bar's lines when stderr is not a terminal (logs, CI: what the tests see).
#include "lhmap/core/progress.h"

#include <gtest/gtest.h>

#include <string>

namespace lhmap {
namespace {

TEST(ProgressBar, ALinePerTenthAndAnHonestSummary) {
  testing::internal::CaptureStderr();
  {
    ProgressBar bar("job", 20);
    for (size_t i = 1; i <= 20; ++i) bar.Update(i, "x");
    bar.Finish();
  }
  const std::string full = testing::internal::GetCapturedStderr();
  EXPECT_NE(full.find("job 2/20 (10%)"), std::string::npos) << full;
  EXPECT_NE(full.find("job 20/20 (100%)"), std::string::npos) << full;
  EXPECT_NE(full.find("job done: 20 in"), std::string::npos) << full;

  // Stopped early (a time limit): the summary says how far it got, not the total.
  testing::internal::CaptureStderr();
  {
    ProgressBar bar("job", 20);
    for (size_t i = 1; i <= 7; ++i) bar.Update(i);
    bar.Finish();
  }
  const std::string stopped = testing::internal::GetCapturedStderr();
  EXPECT_NE(stopped.find("job stopped: 7 of 20 in"), std::string::npos) << stopped;
  EXPECT_EQ(stopped.find("done"), std::string::npos) << stopped;

  // Resumed at 12 (a training run from its checkpoint): the summary says where this run started.
  testing::internal::CaptureStderr();
  {
    ProgressBar bar("job", 20, true, 12);
    for (size_t i = 13; i <= 16; ++i) bar.Update(i);
    bar.Finish();
  }
  const std::string resumed = testing::internal::GetCapturedStderr();
  EXPECT_NE(resumed.find("job 13/20 (65%)"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("job stopped: 16 of 20 (resumed at 12) in"), std::string::npos) << resumed;

  // Disabled: nothing at all.
  testing::internal::CaptureStderr();
  {
    ProgressBar bar("job", 20, false);
    bar.Update(20);
    bar.Finish();
  }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

}  // namespace
}  // namespace lhmap
