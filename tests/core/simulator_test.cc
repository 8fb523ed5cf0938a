// The simulator on configs/sim/tiny.yaml: its output is a KITTI sequence our reader opens, its
// scans agree with each other and with its images, and it is deterministic.
#include "lhmap/sim/simulator.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_map>

#include "lhmap/core/config.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/core/projection.h"
#include "test_util.h"

namespace lhmap {
namespace {
namespace fs = std::filesystem;

// Named tolerances.
constexpr double kMaxMedianOverlapM = 0.06;  // static surfaces of two scans, map frame
constexpr double kRayDepthAgreement = 0.90;  // fraction of points whose camera ray agrees
constexpr double kMinScoreRatio = 1.03;      // GT alignment score over perturbed ones
constexpr int kPerturbations = 8;

SimOptions TinyOptions() { return test::TinySimOptions(); }

// One simulated tiny dataset shared by the tests of this file.
class SimulatorTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir();
    SimulateDataset(TinyOptions(), dir_->path(), false);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static test::TempDir* dir_;
};
test::TempDir* SimulatorTest::dir_ = nullptr;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// Nearest-neighbour distances through a hash grid of `cell` metres (3x3x3 cells searched).
class GridIndex {
 public:
  GridIndex(const std::vector<Eigen::Vector3d>& points, double cell)
      : points_(points), cell_(cell) {
    for (size_t i = 0; i < points.size(); ++i) cells_[Key(points[i])].push_back(i);
  }
  double Nearest(const Eigen::Vector3d& q) const {
    double best = std::numeric_limits<double>::infinity();
    const Eigen::Vector3i c = Cell(q);
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(Key(Eigen::Vector3i(c + Eigen::Vector3i(dx, dy, dz))));
          if (it == cells_.end()) continue;
          for (size_t i : it->second) best = std::min(best, (points_[i] - q).norm());
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t Key(const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c.x()) * 73856093) ^ (static_cast<int64_t>(c.y()) * 19349663) ^
           (static_cast<int64_t>(c.z()) * 83492791);
  }
  int64_t Key(const Eigen::Vector3d& p) const { return Key(Cell(p)); }
  const std::vector<Eigen::Vector3d>& points_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> cells_;
};

// Points of static structure above the ground (walls, trunks, poles, cars) within `radius`.
std::vector<Eigen::Vector3d> NearPointsInMap(const KittiSequence& seq, size_t frame,
                                             const Rigid3d& map_from_velo, double radius) {
  constexpr float kAboveGroundZ = -1.3f;  // the Velodyne is 1.73 m above the road
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : seq.ReadScan(frame).points) {
    if (p.norm() < radius && p.z() > kAboveGroundZ) out.push_back(map_from_velo * p.cast<double>());
  }
  return out;
}

double MedianNearest(const std::vector<Eigen::Vector3d>& queries, const GridIndex& index) {
  std::vector<double> d;
  for (const auto& q : queries) d.push_back(index.Nearest(q));
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

TEST_F(SimulatorTest, OurKittiReaderReadsTheOutput) {
  const KittiSequence seq(dir_->path(), "00");
  EXPECT_EQ(seq.size(), 5u);
  EXPECT_EQ(seq.camera2().width, 620);
  EXPECT_EQ(seq.camera2().height, 188);
  EXPECT_DOUBLE_EQ(seq.camera2().fx, 359.428);
  EXPECT_TRUE(seq.has_poses());
  // KITTI's convention: camera 0 at frame 0 is the map frame.
  EXPECT_LT(seq.MapFromCam0(0).translation.norm(), 1e-9);
  EXPECT_LT(RotationAngle(seq.MapFromCam0(0), Rigid3d()), 1e-9);
  // 5-15 m/s at 10 Hz.
  for (size_t i = 1; i < seq.size(); ++i) {
    const double step = TranslationDistance(seq.MapFromCam0(i - 1), seq.MapFromCam0(i));
    EXPECT_GE(step, 0.5 - 1e-6);
    EXPECT_LE(step, 1.5 + 1e-6);
  }
  const LidarScan scan = seq.ReadScan(0);
  EXPECT_GT(scan.size(), 60000u);  // 64 x 1900 rays, most of them hit something
  for (float r : scan.reflectance) {
    ASSERT_GE(r, 0.0f);
    ASSERT_LE(r, 1.0f);
  }
  // The written calibration is sequence 00's Tr and camera-2 offset.
  EXPECT_NEAR(seq.calibration().Cam2FromCam0().translation.x(), 0.059938577872451784, 1e-9);
  EXPECT_NEAR(seq.calibration().tr(2, 3), -2.921968648686e-01, 1e-12);
}

TEST_F(SimulatorTest, ScansOverlapInTheMapFrame) {
  const KittiSequence seq(dir_->path(), "00");
  const auto first = NearPointsInMap(seq, 0, seq.MapFromVelo(0), 20.0);
  const GridIndex index(first, 0.5);
  const auto last = NearPointsInMap(seq, 4, seq.MapFromVelo(4), 20.0);
  const double median = MedianNearest(last, index);
  EXPECT_LT(median, kMaxMedianOverlapM);
  // A wrong pose (0.3 m off) is clearly worse: the test can fail.
  Rigid3d shifted = seq.MapFromVelo(4);
  shifted.translation.x() += 0.3;
  EXPECT_GT(MedianNearest(NearPointsInMap(seq, 4, shifted, 20.0), index), 2.0 * median);
}

TEST_F(SimulatorTest, LidarPointsLandOnWhatTheCameraSees) {
  const KittiSequence seq(dir_->path(), "00");
  const SequenceSimulator sim(TinyOptions(), 0);
  const Rigid3d cam2_from_velo = seq.calibration().Cam2FromVelo();
  ProjectionOptions no_filter;
  no_filter.occlusion_filter = false;
  std::mt19937_64 rng(5);
  for (size_t f = 0; f < seq.size(); ++f) {
    std::vector<Eigen::Vector3f> in_cam;
    for (const auto& p : seq.ReadScan(f).points) {
      in_cam.push_back((cam2_from_velo * p.cast<double>()).cast<float>());
    }
    // Each projected point's depth along its camera ray equals the first surface the camera sees
    // there, unless parallax between LiDAR and camera hides it.
    const DepthImage depth = ProjectPoints(in_cam, seq.camera2(), no_filter);
    int agree = 0, total = 0;
    for (size_t k = 0; k < depth.occupied.size(); k += 7) {
      const cv::Point px = depth.occupied[k];
      const Eigen::Vector3f p = in_cam[depth.index.at<int32_t>(px)];
      const Eigen::Vector2d exact = seq.camera2().Project(p.cast<double>());
      const double ray = sim.DepthAlongPixelRay(f, exact);
      ++total;
      if (ray > 0 && std::abs(ray - p.norm()) < 0.1 + 0.03 * p.norm()) ++agree;
    }
    ASSERT_GT(total, 100);
    EXPECT_GT(static_cast<double>(agree) / total, kRayDepthAgreement) << "frame " << f;

    // Depth edges line up with image edges better at the truth than 0.3 m and 1.5 deg off (on
    // average over perturbations in random directions).
    const cv::Mat image = seq.ReadImage(f);
    const double at_truth = AlignmentScore(image, ProjectPoints(in_cam, seq.camera2(), {}));
    double off = 0.0;
    for (int k = 0; k < kPerturbations; ++k) {
      const Rigid3d delta = test::FixedSizePerturbation(rng, 0.3, 1.5);
      std::vector<Eigen::Vector3f> perturbed;
      for (const auto& p : in_cam) perturbed.push_back((delta * p.cast<double>()).cast<float>());
      off += AlignmentScore(image, ProjectPoints(perturbed, seq.camera2(), {})) / kPerturbations;
    }
    EXPECT_GT(at_truth, kMinScoreRatio * off) << "frame " << f << ": " << at_truth << " vs " << off;
  }
}

TEST_F(SimulatorTest, TheSameSeedGivesIdenticalFilesAnotherSeedAnotherWorld) {
  test::TempDir again, other;
  SimulateDataset(TinyOptions(), again.path(), false);
  for (const auto& entry : fs::recursive_directory_iterator(dir_->path() + "/sequences")) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), dir_->path());
    ASSERT_EQ(ReadAll(entry.path()), ReadAll(fs::path(again.path()) / rel)) << rel;
  }
  EXPECT_EQ(ReadAll(dir_->path() + "/poses/00.txt"), ReadAll(again.path() + "/poses/00.txt"));
  SimOptions o = TinyOptions();
  o.seeds = {2};
  SimulateDataset(o, other.path(), false);
  EXPECT_NE(ReadAll(dir_->path() + "/poses/00.txt"), ReadAll(other.path() + "/poses/00.txt"));
  EXPECT_NE(ReadAll(dir_->path() + "/sequences/00/image_2/000000.png"),
            ReadAll(other.path() + "/sequences/00/image_2/000000.png"));
}

// The tiny world of seed 1 as the g++ build made it before its draws were put in statements:
// the trajectory (roads, speeds) and the first scan (every object the world builder placed) must
// come out the same from every compiler, so a seed names one world. Printed to 12 digits.
TEST(SimWorld, TheTinyWorldIsPinnedAcrossCompilers) {
  const SequenceSimulator sim(TinyOptions(), 0);
  ASSERT_EQ(sim.num_frames(), 5u);
  const Eigen::Vector3d last = sim.map_from_cam0().back().translation;
  const LidarScan scan = sim.Scan(0);
  double sum_x = 0, sum_range = 0;
  for (const Eigen::Vector3f& p : scan.points) {
    sum_x += p.x();
    sum_range += p.norm();
  }
  constexpr double kPinned = 1e-9;  // relative; the values below carry 12 digits
  EXPECT_NEAR(last.x(), 0.00562316299173, kPinned);
  EXPECT_NEAR(last.y(), -0.0362676554424, kPinned);
  EXPECT_NEAR(last.z(), 4.06031755633, 4.1 * kPinned);
  EXPECT_EQ(scan.size(), 113400u);
  EXPECT_NEAR(sum_x, -33751.8116192, 33752 * kPinned);
  EXPECT_NEAR(sum_range, 1547094.88177, 1547095 * kPinned);
}

TEST(SimOptions, BadConfigsNameTheKey) {
  Config config = Config::FromString("sim: {sequences: ['00', '01'], seeds: [1]}", "s.yaml");
  SimOptions o;
  try {
    LoadSimOptions(config, &o);
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("sequences, seeds and frames must have the same length"),
              std::string::npos)
        << e.what();
  }
  Config typo = Config::FromString("sim: {wrld: {roads_x: 3}}", "t.yaml");
  LoadSimOptions(typo, &o);
  EXPECT_THROW(typo.RejectUnusedSections(), ConfigError);
  Config range = Config::FromString("sim: {lidar: {beams: 1}}", "r.yaml");
  EXPECT_THROW(LoadSimOptions(range, &o), ConfigError);
}

}  // namespace
}  // namespace lhmap
