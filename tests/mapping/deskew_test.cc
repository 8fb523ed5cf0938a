// De-skewing a LiDAR sweep (lhmap/mapping/deskew.h): the sweep's timing, a sweep measured along a
// curved drive brought back to the frame's time, the motion at a sequence's ends, bad input;
// build-map on swept scans of two walls across the road; and simulated sweeps
// (sim.lidar.sweep_motion) overlap as instant scans do only de-skewed.
#include "lhmap/mapping/deskew.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/mapping/map_build.h"
#include "lhmap/mapping/refine_poses.h"
#include "lhmap/sim/simulator.h"
#include "test_util.h"

namespace lhmap {
namespace {

constexpr double kPeriodS = 0.1;        // KITTI's 10 Hz
constexpr double kSpeedMps = 12.0;      // a city drive, a little faster than the raw drive's
constexpr double kYawRateRadps = 0.35;  // a bend of ~34 m radius
constexpr double kTimeTolS = 1e-4;      // the table's azimuth step is ~0.03 ms
// The interpolation between frame poses follows the chord of the arc: within half a frame interval
// its deviation from the arc is at most the chord's sagitta R (1 - cos(w dt / 2)), 5.2 mm here.
constexpr double kArcToleranceM = 0.006;

// The sensor driving along an arc at constant speed and yaw rate: map_from_velo at time t.
Rigid3d ArcPose(double t) {
  const double yaw = kYawRateRadps * t;
  const double radius = kSpeedMps / kYawRateRadps;
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())),
                 Eigen::Vector3d(radius * std::sin(yaw), radius * (1.0 - std::cos(yaw)), 1.73));
}

TEST(DeskewTest, TheSweepTurnsClockwiseAndFacesForwardAtTheFramesTime) {
  SweepMotion m;
  m.sweep_period_s = kPeriodS;
  const SweepDeskew deskew(m);
  EXPECT_NEAR(deskew.TimeOffset({10.0f, 0.0f, 0.0f}), 0.0, kTimeTolS);            // forward
  EXPECT_NEAR(deskew.TimeOffset({0.0f, 10.0f, 0.0f}), -kPeriodS / 4, kTimeTolS);  // left: before
  EXPECT_NEAR(deskew.TimeOffset({0.0f, -10.0f, 0.0f}), kPeriodS / 4, kTimeTolS);  // right: after
  EXPECT_NEAR(std::abs(deskew.TimeOffset({-10.0f, 0.001f, 0.0f})), kPeriodS / 2, kTimeTolS);
  // Without motion the points stay where they are.
  const Eigen::Vector3f p(3.0f, -7.0f, 0.5f);
  EXPECT_LT((deskew(p) - p).norm(), 1e-6f);
}

TEST(DeskewTest, ASweepAlongABendComesBackToTheFramesTime) {
  const std::vector<double> times = {0.0, kPeriodS, 2.0 * kPeriodS};
  const std::vector<Rigid3d> map_from_velo = {ArcPose(-kPeriodS), ArcPose(0.0), ArcPose(kPeriodS)};
  const SweepDeskew deskew(SequenceMotion(map_from_velo, times).At(1));
  const Rigid3d velo_from_map = ArcPose(0.0).Inverse();
  double worst_raw = 0.0, worst = 0.0;
  for (int k = 0; k < 720; ++k) {
    const double azimuth = -M_PI + (k + 0.5) * M_PI / 360.0;
    const double s = -azimuth / (2.0 * M_PI) * kPeriodS;  // the scanner's own clock
    // A point 20 m out at this azimuth, measured from where the sensor was at time s.
    const Eigen::Vector3d measured(20.0 * std::cos(azimuth), 20.0 * std::sin(azimuth), -1.0);
    const Eigen::Vector3d truth = velo_from_map * (ArcPose(s) * measured);
    const Eigen::Vector3f fixed = deskew(measured.cast<float>());
    worst_raw = std::max(worst_raw, (measured - truth).norm());
    worst = std::max(worst, (fixed.cast<double>() - truth).norm());
  }
  EXPECT_GT(worst_raw, 0.5) << "half a sweep at 12 m/s must matter";
  EXPECT_LT(worst, kArcToleranceM) << "raw up to " << worst_raw << " m";
}

TEST(DeskewTest, AtTheSequencesEndsTheOtherNeighboursStepContinues) {
  const std::vector<double> times = {0.0, kPeriodS, 2.0 * kPeriodS};
  const std::vector<Rigid3d> poses = {ArcPose(0.0), ArcPose(kPeriodS), ArcPose(2.0 * kPeriodS)};
  const SequenceMotion motion(poses, times);
  const SweepMotion first = motion.At(0);
  const SweepMotion last = motion.At(2);
  const Rigid3d step = poses[0].Inverse() * poses[1];
  EXPECT_LT(TranslationDistance(first.velo_from_later_velo, step), 1e-9);
  EXPECT_LT(TranslationDistance(first.velo_from_earlier_velo, step.Inverse()), 1e-9);
  EXPECT_LT(
      TranslationDistance(last.velo_from_later_velo, (poses[2].Inverse() * poses[1]).Inverse()),
      1e-9);
  EXPECT_NEAR(first.sweep_period_s, kPeriodS, 1e-12);
  EXPECT_NEAR(last.earlier_dt_s, kPeriodS, 1e-12);
}

TEST(DeskewTest, BadInputIsAClearError) {
  const std::vector<Rigid3d> two(2);
  EXPECT_THROW(SequenceMotion(std::vector<Rigid3d>(1), {0.0}), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.0, 0.1, 0.2}), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.0, 0.1}).At(2), std::invalid_argument);
  EXPECT_THROW(SequenceMotion(two, {0.1, 0.1}), std::invalid_argument);
  SweepMotion m;
  m.sweep_period_s = 0.0;
  EXPECT_THROW(SweepDeskew{m}, std::invalid_argument);
}

// A drive between two walls across the road (30 m ahead of the first frame and 20 m behind it),
// scanned as KITTI's raw sweeps are: every ray cast from where the sensor is at its own time. The
// test fixture drives straight at 1 m a frame (10 m/s).
constexpr double kWallAheadM = 30.0, kWallBehindM = -20.0;
constexpr int kWallFrames = 4;

void WriteSweptWalls(const std::string& root) {
  test::KittiFixtureOptions o;
  o.num_frames = kWallFrames;
  test::WriteKittiFixture(root, o);
  const KittiSequence seq(root, "00");
  std::vector<Rigid3d> map_from_velo;
  for (size_t f = 0; f < seq.size(); ++f) map_from_velo.push_back(seq.MapFromVelo(f));
  const Eigen::Vector3d travel = map_from_velo[0].rotation * Eigen::Vector3d::UnitX();
  for (size_t f = 0; f < seq.size(); ++f) {
    LidarScan scan;
    for (int e = 0; e < 64; ++e) {  // the HDL-64E's beams, +2 to -24.8 deg
      const double elevation = (2.0 - 26.8 * e / 63.0) * M_PI / 180.0;
      for (int k = 0; k < 1440; ++k) {
        const double azimuth = M_PI - 2.0 * M_PI * (k + 0.5) / 1440;  // clockwise from behind
        const double s = -azimuth / (2.0 * M_PI) * kPeriodS;
        // Constant velocity: the pose s after the frame's, from its step to the next frame.
        const size_t g = f + 1 < seq.size() ? f : f - 1;
        const Rigid3d step = map_from_velo[g].Inverse() * map_from_velo[g + 1];
        const Rigid3d pose = map_from_velo[f] * Interpolate(Rigid3d(), step, s / kPeriodS);
        const Eigen::Vector3d d(std::cos(elevation) * std::cos(azimuth),
                                std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
        const Eigen::Vector3d dir = pose.rotation * d;
        const double along = travel.dot(dir), from = travel.dot(pose.translation);
        if (std::abs(along) < 0.2) continue;  // nearly parallel to the walls
        const double range = ((along > 0 ? kWallAheadM : kWallBehindM) - from) / along;
        if (range > 80.0) continue;
        scan.points.push_back((range * d).cast<float>());
        scan.reflectance.push_back(0.5f);
      }
    }
    WriteVelodyneBin(seq.scan_path(f), scan);
  }
}

// The largest distance of a map point from the nearer wall.
double WorstWallDistance(const KittiSequence& seq, const PointMap& map) {
  const Eigen::Vector3d travel = seq.MapFromVelo(0).rotation * Eigen::Vector3d::UnitX();
  double worst = 0.0;
  for (const Eigen::Vector3f& p : map.points) {
    const double x = travel.dot(p.cast<double>());
    worst = std::max(worst, std::min(std::abs(x - kWallAheadM), std::abs(x - kWallBehindM)));
  }
  return worst;
}

// Float coordinates and PCL's voxel centroids of points on a plane stay on it to ~1 mm.
constexpr double kOnTheWallM = 0.005;

TEST(DeskewTest, BuildMapPutsSweptWallsBackWhereTheyAre) {
  test::TempDir dir;
  WriteSweptWalls(dir.path());
  const KittiSequence seq(dir.path(), "00");
  MapBuildOptions o;
  o.outlier_neighbours = 0;  // every point counts
  const double raw = WorstWallDistance(seq, BuildMap(seq, o, false));
  o.deskew = true;
  const PointMap fixed_map = BuildMap(seq, o, false);
  ASSERT_GT(fixed_map.size(), 1000u);
  const double fixed = WorstWallDistance(seq, fixed_map);
  std::printf("farthest map point from its wall: raw sweeps %.3f m, de-skewed %.4f m\n", raw,
              fixed);
  EXPECT_GT(raw, 0.3) << "half a sweep at 10 m/s is 0.5 m";
  EXPECT_LT(fixed, kOnTheWallM) << "raw " << raw;
}

class DeskewSimTest : public ::testing::Test {
 protected:
  static constexpr int kFrames = 12;
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    SimOptions instant = test::TinySimOptions(kFrames);
    SimulateDataset(instant, *dir_ / "instant", false);
    SimOptions sweep = instant;
    sweep.lidar.sweep_motion = true;
    SimulateDataset(sweep, *dir_ / "sweep", false);
  }
  static void TearDownTestSuite() { delete dir_; }
  static test::TempDir* dir_;
};

test::TempDir* DeskewSimTest::dir_ = nullptr;

TEST_F(DeskewSimTest, TheOverlapOfSweepsIsThatOfInstantScansOnlyDeskewed) {
  const KittiSequence instant(*dir_ / "instant", "00");
  const KittiSequence sweep(*dir_ / "sweep", "00");
  OverlapOptions o;
  o.frame_gap = 5;
  const double reference = MedianPointToPlaneOverlap(instant, instant.map_from_cam0(), o);
  const double raw = MedianPointToPlaneOverlap(sweep, sweep.map_from_cam0(), o);
  o.deskew = true;
  const double fixed = MedianPointToPlaneOverlap(sweep, sweep.map_from_cam0(), o);
  std::printf("overlap of scans 5 apart: instant %.4f m, raw sweeps %.4f m, de-skewed %.4f m\n",
              reference, raw, fixed);
  // The city is mostly ground and facades along the road, on which a sweep's smear slides along
  // the surface: the overlap moves by ~20% here (the raw drive's: 0.0200 -> 0.0171 m,
  // docs/maps.md).
  EXPECT_LT(fixed, 1.05 * reference + 1e-4);
  EXPECT_GT(raw, 1.15 * fixed);
}

}  // namespace
}  // namespace lhmap
