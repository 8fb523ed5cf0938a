// The forward search's pieces (lhmap/pipeline/forward_search.h): the scan's offsets, the median
// flow length that scores a start, and the smoothed minimum that picks one.
#include "lhmap/pipeline/forward_search.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace lhmap::pipeline {
namespace {

constexpr double kExact = 1e-12;
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(ForwardSearchTest, OffsetsAreSymmetricStepsThroughZeroWithinTheRange) {
  ForwardSearchOptions o;
  o.range_m = 2.0;
  o.step_m = 0.25;
  const std::vector<double> offsets = ForwardSearchOffsets(o);
  ASSERT_EQ(offsets.size(), 17u);
  EXPECT_NEAR(offsets.front(), -2.0, kExact);
  EXPECT_NEAR(offsets[8], 0.0, kExact);
  EXPECT_NEAR(offsets.back(), 2.0, kExact);
  o.range_m = 0.9;  // not a multiple of the step: the last step within it
  o.step_m = 0.4;
  const std::vector<double> within = ForwardSearchOffsets(o);
  ASSERT_EQ(within.size(), 5u);
  EXPECT_NEAR(within.back(), 0.8, kExact);
  o.range_m = 0.0;
  EXPECT_EQ(ForwardSearchOffsets(o), std::vector<double>({0.0}));
}

// A pick at the scan's first or last offset is at its end (the flag's rule); a scan of one offset
// has no end to be at.
TEST(ForwardSearchTest, OnlyTheFirstAndLastOffsetsAreAtTheEnd) {
  ForwardSearchOptions o;
  o.range_m = 2.0;
  o.step_m = 0.25;
  EXPECT_TRUE(AtEndOfScan(o, -2.0));
  EXPECT_TRUE(AtEndOfScan(o, 2.0));
  for (const double inside : {-1.75, 0.0, 1.75}) EXPECT_FALSE(AtEndOfScan(o, inside)) << inside;
  o.range_m = 0.9;  // the last step within the range, 0.8 m, is its end
  o.step_m = 0.4;
  EXPECT_TRUE(AtEndOfScan(o, 0.8));
  EXPECT_FALSE(AtEndOfScan(o, 0.4));
  o.range_m = 0.0;
  EXPECT_FALSE(AtEndOfScan(o, 0.0));
}

TEST(ForwardSearchTest, ChecksNameTheKey) {
  ForwardSearchOptions o;
  EXPECT_NO_THROW(o.Check());
  o.before_pass = 11;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  o.before_pass = 3;
  o.step_m = 0.0;
  try {
    o.Check();
    ADD_FAILURE() << "a zero step passed";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("forward_search.step_m"), std::string::npos) << e.what();
  }
  o.step_m = 0.001;  // 4000 starts from +-2 m
  o.range_m = 2.0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
}

TEST(ForwardSearchTest, TheScoreIsTheMedianFlowLengthAtThePixels) {
  cv::Mat fx = cv::Mat::zeros(4, 5, CV_32F), fy = cv::Mat::zeros(4, 5, CV_32F);
  fx.at<float>(0, 0) = 3.0f;  // length 5
  fy.at<float>(0, 0) = 4.0f;
  fx.at<float>(1, 2) = -1.0f;    // length 1
  fy.at<float>(3, 4) = 100.0f;   // length 100, an outlier the median ignores
  fx.at<float>(2, 2) = 1000.0f;  // not among the pixels
  const std::vector<cv::Point> pixels = {{0, 0}, {2, 1}, {4, 3}};
  EXPECT_NEAR(MedianFlowLength(fx, fy, pixels), 5.0, kExact);
  EXPECT_EQ(MedianFlowLength(fx, fy, {}), kInf);
}

TEST(ForwardSearchTest, TheSmoothedMinimumPrefersABroadValleyToOneLowScore) {
  // One low score at index 1 between high ones; a broad valley around index 5.
  const std::vector<double> scores = {9, 1, 9, 9, 4, 3, 4, 9, 9};
  EXPECT_EQ(SmoothedArgmin(scores, 0, 4), 1);
  EXPECT_EQ(SmoothedArgmin(scores, 1, 4), 5);
  // Scores without a finite value around them are left out of the average; none finite: -1.
  EXPECT_EQ(SmoothedArgmin({kInf, 2, 1, 1, kInf}, 1, 0), 3);
  EXPECT_EQ(SmoothedArgmin({kInf, kInf}, 1, 0), -1);
  // Equal scores (a flow that says "stay" everywhere): the one nearest the preferred index.
  EXPECT_EQ(SmoothedArgmin({0, 0, 0, 0, 0}, 2, 2), 2);
  EXPECT_EQ(SmoothedArgmin({0, 0, 0, 0, 0}, 0, 3), 3);
}

}  // namespace
}  // namespace lhmap::pipeline
