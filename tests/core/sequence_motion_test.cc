// The sensor's motion between frames (lhmap/core/sequence_motion.h): its pose at a time between
// two frames follows a constant-velocity drive, the sequence's ends continue the one step there
// is, and bad input is a clear error.
#include "lhmap/core/sequence_motion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace lhmap {
namespace {

constexpr double kIntervalS = 0.1;
constexpr double kSpeedMps = 10.0;
constexpr double kYawRateRadps = 0.3;
constexpr double kTol = 1e-9;

// A drive at constant speed and yaw rate along an arc: map_from_velo at time t. Between frames
// the interpolation (slerp and linear) follows the chord, so only rotation and the frames
// themselves are exact; the position halfway is the chord's midpoint.
Rigid3d ArcPose(double t) {
  const double yaw = kYawRateRadps * t;
  const double radius = kSpeedMps / kYawRateRadps;
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                 Eigen::Vector3d(radius * std::sin(yaw), radius * (1.0 - std::cos(yaw)), 1.73));
}

SequenceMotion ArcSequence(int frames) {
  std::vector<Rigid3d> poses;
  std::vector<double> times;
  for (int i = 0; i < frames; ++i) {
    poses.push_back(ArcPose(i * kIntervalS));
    times.push_back(i * kIntervalS);
  }
  return SequenceMotion(poses, times);
}

double Yaw(const Rigid3d& pose) {
  const Eigen::Matrix3d r = pose.rotation.toRotationMatrix();
  return std::atan2(r(1, 0), r(0, 0));
}

TEST(SequenceMotionTest, BetweenFramesThePoseMovesAtConstantVelocity) {
  const SequenceMotion motion = ArcSequence(4);
  EXPECT_NEAR(motion.sweep_period_s(), kIntervalS, kTol);
  // At offset 0 the frame's own pose; a whole interval later, the next frame's.
  const Rigid3d at_frame = motion.MapFromVeloAt(1, 0.0);
  EXPECT_LT((at_frame.translation - ArcPose(kIntervalS).translation).norm(), kTol);
  const Rigid3d next = motion.MapFromVeloAt(1, kIntervalS);
  EXPECT_LT((next.translation - ArcPose(2 * kIntervalS).translation).norm(), 1e-6);
  // A quarter interval before and after: the heading turned by a quarter of the step, and the
  // position a quarter of the chord towards the neighbour on that side.
  for (const double offset : {-0.25 * kIntervalS, 0.25 * kIntervalS}) {
    const Rigid3d p = motion.MapFromVeloAt(1, offset);
    EXPECT_NEAR(Yaw(p), kYawRateRadps * (kIntervalS + offset), kTol) << offset;
    const Rigid3d neighbour = ArcPose(offset > 0 ? 2 * kIntervalS : 0.0);
    const Eigen::Vector3d expected =
        at_frame.translation + 0.25 * (neighbour.translation - at_frame.translation);
    EXPECT_LT((p.translation - expected).norm(), 1e-6) << offset;
  }
}

TEST(SequenceMotionTest, AtTheEndsTheOneStepContinues) {
  const SequenceMotion motion = ArcSequence(3);
  // Before the first frame: the step to the second frame, backwards.
  const Rigid3d before_first = motion.MapFromVeloAt(0, -kIntervalS);
  const Rigid3d step = ArcPose(0.0).Inverse() * ArcPose(kIntervalS);
  const Rigid3d expected_first = ArcPose(0.0) * step.Inverse();
  EXPECT_LT((before_first.translation - expected_first.translation).norm(), 1e-6);
  EXPECT_NEAR(Yaw(before_first), -kYawRateRadps * kIntervalS, kTol);
  // After the last frame: the step from the one before, continued.
  const Rigid3d after_last = motion.MapFromVeloAt(2, kIntervalS);
  const Rigid3d last_step = ArcPose(kIntervalS).Inverse() * ArcPose(2 * kIntervalS);
  const Rigid3d expected_last = ArcPose(2 * kIntervalS) * last_step;
  EXPECT_LT((after_last.translation - expected_last.translation).norm(), 1e-6);
  EXPECT_NEAR(Yaw(after_last), kYawRateRadps * 3 * kIntervalS, kTol);
  const SweepMotion m = motion.At(0);
  EXPECT_NEAR(m.earlier_dt_s, kIntervalS, kTol);
  EXPECT_NEAR(m.later_dt_s, kIntervalS, kTol);
}

TEST(SequenceMotionTest, BadInputIsAClearError) {
  const std::vector<Rigid3d> two(2);
  EXPECT_THROW(SequenceMotion(std::vector<Rigid3d>(1), {0.0}), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.0}), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.2, 0.1}), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.0, 0.1}).At(2), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.0, 0.1}).MapFromVeloAt(5, 0.01), std::invalid_argument);
  try {
    SequenceMotion(std::vector<Rigid3d>(3), {0.0, 0.1, 0.1});
    FAIL() << "times that do not increase must be refused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("frame 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lhmap
