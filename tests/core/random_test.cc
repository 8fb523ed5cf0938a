// The project's own uniform draws (lhmap/core/random.h): where the standard library is libstdc++,
// they give exactly what its distributions give, so streams drawn with std:: before keep their
// values; on any library they are the same numbers.
#include "lhmap/core/random.h"

#include <gtest/gtest.h>

namespace lhmap {
namespace {

constexpr int kDraws = 200000;

TEST(Random, DrawsStayInTheirRanges) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < kDraws; ++i) {
    const double x = UniformReal(rng, -2.0, 1.0);
    ASSERT_GE(x, -2.0);
    ASSERT_LT(x, 1.0);
    ASSERT_LT(UniformIndex(rng, 7), 7u);
  }
  EXPECT_EQ(UniformIndex(rng, 1), 0u);
}

TEST(Random, TheProductOf64BitNumbersIsExact) {
  uint64_t high = 0, low = 0;
  Multiply128(~0ull, ~0ull, &high, &low);  // (2^64 - 1)^2 = 2^128 - 2^65 + 1
  EXPECT_EQ(high, ~0ull - 1);
  EXPECT_EQ(low, 1u);
  Multiply128(1ull << 63, 6, &high, &low);
  EXPECT_EQ(high, 3u);
  EXPECT_EQ(low, 0u);
}

#if defined(__GLIBCXX__)
TEST(Random, MatchesLibstdcxxDistributionsBitForBit) {
  std::mt19937_64 a(7), b(7);
  for (int i = 0; i < kDraws; ++i) {
    const double lo = -3.5 + i % 7, hi = lo + i % 13 + 0.25;
    ASSERT_EQ(std::uniform_real_distribution<double>(lo, hi)(a), UniformReal(b, lo, hi)) << i;
    const uint64_t n = 1 + (i % 9 == 0 ? i * 2654435761ull : i % 7);
    ASSERT_EQ(std::uniform_int_distribution<uint64_t>(0, n - 1)(a), UniformIndex(b, n)) << i;
    ASSERT_EQ(static_cast<uint64_t>(std::uniform_int_distribution<int>(0, 6)(a)),
              UniformIndex(b, 7))
        << i;
  }
}
#endif

}  // namespace
}  // namespace lhmap
