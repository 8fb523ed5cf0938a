// Pose refinement on a simulated sequence whose poses are given a heading drift like the KITTI raw
// drive's GPS/IMU ones (1.3 degrees: the positions run off sideways) plus seeded noise: the refined
// poses come back to the truth, and the scans' overlap says so.
#include "lhmap/mapping/refine_poses.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "lhmap/core/io.h"
#include "lhmap/core/kitti.h"
#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kHeadingDriftDeg = 1.3;  // the raw drive's (its README)
constexpr double kNoiseM = 0.02;          // per axis, Gaussian
constexpr double kNoiseDeg = 0.1;
constexpr double kRefinedM = 0.03;  // the bound on every refined pose
constexpr double kRefinedDeg = 0.1;
constexpr int kFrames = 24;

class RefinePosesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    test::SimulateTiny(dir_->path(), kFrames);
  }
  static void TearDownTestSuite() { delete dir_; }

  // The truth with the trajectory turned about frame 0 by the heading drift (camera y is the
  // vertical), each later pose with noise.
  static std::vector<Rigid3d> Drifted(const std::vector<Rigid3d>& truth, uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> t(0.0, kNoiseM), r(0.0, kNoiseDeg * M_PI / 180.0);
    const Eigen::Quaterniond heading(
        Eigen::AngleAxisd(kHeadingDriftDeg * M_PI / 180.0, Eigen::Vector3d::UnitY()));
    std::vector<Rigid3d> drifted;
    for (size_t i = 0; i < truth.size(); ++i) {
      Rigid3d p(truth[i].rotation, heading * truth[i].translation);
      if (i > 0) {
        const Eigen::Vector3d axis(r(rng), r(rng), r(rng));
        p = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(axis.norm(), axis.normalized())),
                    Eigen::Vector3d(t(rng), t(rng), t(rng))) *
            p;
      }
      drifted.push_back(p);
    }
    return drifted;
  }

  static test::TempDir* dir_;
};

test::TempDir* RefinePosesTest::dir_ = nullptr;

TEST_F(RefinePosesTest, ADriftingTrajectoryComesBackToTheTruth) {
  KittiSequence seq(dir_->path(), "00");
  const std::vector<Rigid3d> truth = seq.map_from_cam0();
  const std::vector<Rigid3d> drifted = Drifted(truth, 5);
  double worst_drift = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    worst_drift = std::max(worst_drift, TranslationDistance(drifted[i], truth[i]));
  }
  ASSERT_GT(worst_drift, 0.3) << "the drift must matter";
  const PoseRefinementResult r = RefinePoses(seq, drifted, PoseRefinementOptions(), false);
  ASSERT_EQ(r.map_from_cam0.size(), truth.size());
  EXPECT_EQ(r.rejected, 0);
  double worst_m = 0.0, worst_deg = 0.0;
  for (size_t i = 0; i < truth.size(); ++i) {
    SCOPED_TRACE(i);
    const PoseError e = ComputePoseError(r.map_from_cam0[i], truth[i]);
    EXPECT_LT(e.translation_m, kRefinedM);
    EXPECT_LT(e.rotation_deg, kRefinedDeg);
    worst_m = std::max(worst_m, e.translation_m);
    worst_deg = std::max(worst_deg, e.rotation_deg);
  }
  std::printf("drift up to %.3f m; refined poses within %.4f m and %.4f deg of the truth\n",
              worst_drift, worst_m, worst_deg);
  OverlapOptions overlap;
  overlap.frame_gap = 5;
  const double before = MedianPointToPlaneOverlap(seq, drifted, overlap);
  const double after = MedianPointToPlaneOverlap(seq, r.map_from_cam0, overlap);
  const double at_truth = MedianPointToPlaneOverlap(seq, truth, overlap);
  EXPECT_GT(before, 2.0 * after) << before << " -> " << after;
  EXPECT_LT(after, at_truth + 0.005) << after << " (truth " << at_truth << ")";
}

TEST_F(RefinePosesTest, NdtRefinesToo) {
  KittiSequence seq(dir_->path(), "00");
  const std::vector<Rigid3d> truth = seq.map_from_cam0();
  PoseRefinementOptions o;
  o.method = RegistrationMethod::kNdt;
  o.passes = 1;
  const PoseRefinementResult r = RefinePoses(seq, Drifted(truth, 9), o, false);
  constexpr double kNdtM = 0.1;  // NDT at 1 m cells is coarser than GICP
  for (size_t i = 0; i < truth.size(); ++i) {
    EXPECT_LT(TranslationDistance(r.map_from_cam0[i], truth[i]), kNdtM) << i;
  }
}

TEST_F(RefinePosesTest, BadInputIsAClearError) {
  KittiSequence seq(dir_->path(), "00");
  std::vector<Rigid3d> few(3);
  EXPECT_THROW(RefinePoses(seq, few, PoseRefinementOptions(), false), std::invalid_argument);
  PoseRefinementOptions o;
  o.neighbours = 0;
  EXPECT_THROW(o.Check(), std::invalid_argument);
  // UsePoses checks the file and its frame count.
  WriteKittiPoses(*dir_ / "short.txt", few);
  EXPECT_THROW(seq.UsePoses(*dir_ / "short.txt"), FileError);
  EXPECT_THROW(seq.UsePoses(*dir_ / "missing.txt"), FileError);
  WriteKittiPoses(*dir_ / "truth.txt", seq.map_from_cam0());
  EXPECT_NO_THROW(seq.UsePoses(*dir_ / "truth.txt"));
}

}  // namespace
}  // namespace lhmap
