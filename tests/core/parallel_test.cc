// ForEachBlock (core/parallel.h): every index once, in blocks of the asked size, the first
// exception rethrown, bad arguments refused; AppendInBlockOrder's join; the thread count's setting.
#include "lhmap/core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

namespace lhmap {
namespace {

// Restores the calling thread's parallel thread count at the end of a test.
class ThreadsGuard {
 public:
  ThreadsGuard() : threads_(ParallelThreads()) {}
  ~ThreadsGuard() { SetParallelThreads(threads_); }

 private:
  int threads_;
};

TEST(ForEachBlock, VisitsEveryIndexOnceInBlocksOfTheAskedSize) {
  ThreadsGuard guard;
  for (const int threads : {1, 3}) {
    SetParallelThreads(threads);
    for (const auto& [n, size] :
         {std::pair<int64_t, int64_t>{0, 4}, {1, 4}, {8, 4}, {9, 4}, {1000, 7}, {5, 100}}) {
      std::vector<std::atomic<int>> visits(static_cast<size_t>(n));
      std::vector<std::pair<int64_t, int64_t>> bounds(static_cast<size_t>(NumBlocks(n, size)));
      ForEachBlock(n, size, [&](int64_t block, int64_t begin, int64_t end) {
        bounds[static_cast<size_t>(block)] = {begin, end};
        for (int64_t i = begin; i < end; ++i) ++visits[static_cast<size_t>(i)];
      });
      EXPECT_EQ(static_cast<int64_t>(bounds.size()), n == 0 ? 0 : (n + size - 1) / size);
      for (size_t b = 0; b < bounds.size(); ++b) {
        EXPECT_EQ(bounds[b].first, static_cast<int64_t>(b) * size);
        EXPECT_EQ(bounds[b].second, std::min(n, static_cast<int64_t>(b + 1) * size));
      }
      for (const auto& v : visits) EXPECT_EQ(v.load(), 1) << "n " << n << ", block " << size;
    }
  }
}

TEST(ForEachBlock, RethrowsTheFirstExceptionAfterTheBlocks) {
  ThreadsGuard guard;
  SetParallelThreads(2);
  std::atomic<int> started{0};
  EXPECT_THROW(ForEachBlock(100, 1,
                            [&](int64_t block, int64_t, int64_t) {
                              ++started;
                              if (block % 10 == 3) throw std::runtime_error("block failed");
                            }),
               std::runtime_error);
  EXPECT_GE(started.load(), 1);
  EXPECT_LE(started.load(), 100);
  // The loop still works afterwards.
  int sum = 0;
  ForEachBlock(10, 10, [&](int64_t, int64_t begin, int64_t end) { sum += end - begin; });
  EXPECT_EQ(sum, 10);
}

TEST(AppendInBlockOrder, JoinsTheBlocksItemsInBlockOrderOnAnyThreadCount) {
  ThreadsGuard guard;
  // Each block keeps the odd indices of its range: the joined items are all odd indices in order.
  auto odd = [](int64_t begin, int64_t end, std::vector<int64_t>& items) {
    for (int64_t i = begin; i < end; ++i) {
      if (i % 2 == 1) items.push_back(i);
    }
  };
  std::vector<int64_t> want;
  for (int64_t i = 1; i < 1001; i += 2) want.push_back(i);
  std::vector<std::vector<int64_t>> scratch(3, std::vector<int64_t>{-5});  // stale items
  for (const int threads : {1, 3}) {
    SetParallelThreads(threads);
    std::vector<int64_t> got = {-1};  // appended to
    AppendInBlockOrder(1001, 7, odd, &got, &scratch);
    ASSERT_EQ(got.front(), -1);
    got.erase(got.begin());
    EXPECT_EQ(got, want) << threads << " threads";
    std::vector<int64_t> without_scratch;
    AppendInBlockOrder(1001, 7, odd, &without_scratch);
    EXPECT_EQ(without_scratch, want);
  }
}

TEST(ForEachBlock, RefusesBadArguments) {
  EXPECT_THROW(NumBlocks(10, 0), std::invalid_argument);
  EXPECT_THROW(ForEachBlock(10, -1, [](int64_t, int64_t, int64_t) {}), std::invalid_argument);
  EXPECT_THROW(SetParallelThreads(0), std::invalid_argument);
  EXPECT_GE(ParallelThreads(), 1);
}

}  // namespace
}  // namespace lhmap
