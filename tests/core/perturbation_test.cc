// The evaluation protocol's perturbations and the perturbation file.
#include "lhmap/core/perturbation.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lhmap/core/io.h"
#include "test_util.h"

namespace lhmap {
namespace {

TEST(Perturbation, StaysInsideTheProtocolRangesWithTheVerticalCap) {
  std::mt19937_64 rng(5);
  double max_abs_ty_up = 0.0;
  for (int i = 0; i < 2000; ++i) {
    const Rigid3d d = SamplePerturbation(rng, 2.0, 10.0);
    const Eigen::Vector3d euler = d.EulerXYZ() * 180.0 / M_PI;
    ASSERT_LE(euler.cwiseAbs().maxCoeff(), 10.0 + 1e-9);
    ASSERT_LE(d.translation.cwiseAbs().maxCoeff(), 2.0);
    ASSERT_GE(d.translation.y(), -1.0);  // camera y points down: at most 1 m up
    max_abs_ty_up = std::max(max_abs_ty_up, -d.translation.y());
  }
  EXPECT_GT(max_abs_ty_up, 0.9);  // the cap is reached, not a narrower range
}

TEST(Perturbation, ListsAreSeededAndTheFileRoundTripsExactly) {
  const std::vector<size_t> frames = {0, 5, 10, 15};
  const auto a = SamplePerturbations(frames, 42, 2.0, 10.0);
  const auto b = SamplePerturbations(frames, 42, 2.0, 10.0);
  const auto c = SamplePerturbations(frames, 43, 2.0, 10.0);
  ASSERT_EQ(a.size(), 4u);
  EXPECT_EQ(a[2].frame, 10u);
  EXPECT_EQ(a[3].delta.translation, b[3].delta.translation);
  EXPECT_NE(a[3].delta.translation, c[3].delta.translation);

  test::TempDir dir;
  WritePerturbations(dir / "p.csv", a, "seed 42\nsecond line");
  const auto read = ReadPerturbations(dir / "p.csv");
  ASSERT_EQ(read.size(), a.size());
  constexpr double kDigits = 1e-15;  // 17 significant digits
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(read[i].frame, a[i].frame);
    EXPECT_LT((read[i].delta.translation - a[i].delta.translation).norm(), kDigits);
    EXPECT_LT(read[i].delta.rotation.angularDistance(a[i].delta.rotation), 1e-12);
  }
  // What was read once is reproduced bit for bit by a second round trip.
  WritePerturbations(dir / "q.csv", read, "seed 42\nsecond line");
  const auto again = ReadPerturbations(dir / "q.csv");
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(again[i].delta.translation, read[i].delta.translation);
    EXPECT_EQ(again[i].delta.rotation.coeffs(), read[i].delta.rotation.coeffs());
  }
  EXPECT_EQ(ReadTextFile(dir / "q.csv").substr(0, 9), "# seed 42");
}

TEST(Perturbation, BadFilesNameTheFileAndLine) {
  test::TempDir dir;
  const std::string header = "frame,tx_m,ty_m,tz_m,qx,qy,qz,qw\n";
  auto error_of = [&](const std::string& text) {
    test::WriteText(dir / "p.csv", text);
    try {
      ReadPerturbations(dir / "p.csv");
    } catch (const FileError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error_of("").find("no header line"), std::string::npos);
  EXPECT_NE(error_of("1,2,3\n").find("p.csv:1: expected the header"), std::string::npos);
  EXPECT_NE(error_of(header + "1,0,0,0,0,0,0\n").find("p.csv:2: expected 8"), std::string::npos);
  EXPECT_NE(error_of(header + "1,0,0,nan,0,0,0,1\n").find("p.csv:2: a number is not finite"),
            std::string::npos);
  EXPECT_NE(error_of(header + "1,0,0,0,0,0,0,2\n").find("p.csv:2: the quaternion"),
            std::string::npos);
  EXPECT_NE(error_of(header + "-1,0,0,0,0,0,0,1\n").find("p.csv:2: the frame"), std::string::npos);
  EXPECT_NE(error_of(header + "1,0,0,0,0,0,0,1\n1,0,0,0,0,0,0,1\n").find("p.csv:3: frame 1"),
            std::string::npos);
  EXPECT_NE(error_of(header + "1,0,0,0,0,0,0,x\n").find("p.csv:2"), std::string::npos);
  EXPECT_EQ(error_of("# comment\r\n" + header + "3,0.5,0,0,0,0,0,1\r\n"), "no error");
}

// The draws of seed 1 at 2 m / 10 deg, as the g++ build wrote them for the README's demo run
// (out/demo/eval/perturbations.csv, frames 0 and 1) before the draws were put in statements:
// every build, g++ or clang, libstdc++ or libc++, must give them to the last digit.
TEST(Perturbation, SeededDrawsArePinnedAcrossCompilers) {
  const auto p = SamplePerturbations({0, 1}, 1, 2.0, 10.0);
  ASSERT_EQ(p.size(), 2u);
  constexpr double kPrinted = 1e-15;  // the values are printed with 17 significant digits
  EXPECT_NEAR(p[0].delta.translation.x(), 1.6454321916447072, kPrinted);
  EXPECT_NEAR(p[0].delta.translation.y(), 0.052694341348758833, kPrinted);
  EXPECT_NEAR(p[0].delta.translation.z(), -1.9159030863330919, kPrinted);
  EXPECT_NEAR(p[0].delta.rotation.x(), -0.012529459798171626, kPrinted);
  EXPECT_NEAR(p[0].delta.rotation.y(), -0.062742019569335769, kPrinted);
  EXPECT_NEAR(p[0].delta.rotation.z(), -0.064265114122199082, kPrinted);
  EXPECT_NEAR(p[0].delta.rotation.w(), 0.99587973507064986, kPrinted);
  EXPECT_NEAR(p[1].delta.translation.x(), 0.22471559648951978, kPrinted);
  EXPECT_NEAR(p[1].delta.translation.y(), -0.73164041906603638, kPrinted);
  EXPECT_NEAR(p[1].delta.translation.z(), 0.54092487325494432, kPrinted);
  EXPECT_NEAR(p[1].delta.rotation.x(), 0.011777771153653502, kPrinted);
  EXPECT_NEAR(p[1].delta.rotation.y(), -0.074264138771552676, kPrinted);
  EXPECT_NEAR(p[1].delta.rotation.z(), -0.0041856257585805492, kPrinted);
  EXPECT_NEAR(p[1].delta.rotation.w(), 0.99716026913239031, kPrinted);
}

// Worked examples of CMRNet's row semantics (DatasetVisibilityKitti.py: H = T * Euler 'XYZ',
// the network's target inverse(H); evaluate_iterative_single_CALIB.py: the map, stored as camera
// 2's (z, x, y), is moved by inverse(H); the initial error is H's translation and angle).
constexpr double kExact = 1e-12;

TEST(CmrnetPerturbation, ATranslationAlongStoredXPutsTheCameraAheadOnItsAxis) {
  // Stored x is the camera's z (forward): the points come 1 m closer, the camera is 1 m ahead.
  const Rigid3d d = DeltaFromCmrnetRow({1, 0, 0}, {0, 0, 0});
  EXPECT_LT((d.translation - Eigen::Vector3d(0, 0, -1)).norm(), kExact);
  EXPECT_LT(d.rotation.angularDistance(Eigen::Quaterniond::Identity()), kExact);
  // At a ground truth of identity the perturbed camera's centre is (0, 0, 1).
  EXPECT_LT((d.Inverse().translation - Eigen::Vector3d(0, 0, 1)).norm(), kExact);
  // Stored z is the camera's y (down): CMRNet's cap tz <= 1 m is this project's dt_y >= -1 m.
  const Rigid3d down = DeltaFromCmrnetRow({0, 0, 0.5}, {0, 0, 0});
  EXPECT_LT((down.translation - Eigen::Vector3d(0, -0.5, 0)).norm(), kExact);
}

TEST(CmrnetPerturbation, EachEulerAngleTurnsAboutItsStoredAxisTheOtherWay) {
  const double a = 0.1;
  const Eigen::Vector3d camera_axis_of[3] = {Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(),
                                             Eigen::Vector3d::UnitY()};
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d euler = Eigen::Vector3d::Zero();
    euler[k] = a;
    const Rigid3d d = DeltaFromCmrnetRow(Eigen::Vector3d::Zero(), euler);
    const Eigen::Quaterniond expected(Eigen::AngleAxisd(-a, camera_axis_of[k]));
    EXPECT_LT(d.rotation.angularDistance(expected), kExact) << "angle " << k;
    EXPECT_LT(d.translation.norm(), kExact);
  }
}

TEST(CmrnetPerturbation, AGeneralRowMatchesTheMatrixProductAndItsInitialError) {
  const Eigen::Vector3d t(-0.6706729513179508, -0.7010942167321903, -1.1314678112172674);
  const double rx = -0.08447004328440559, ry = -0.01718044989788907, rz = -0.15702067065807793;
  // H = [Rz Ry Rx | t] written out; P maps camera (x, y, z) to stored (z, x, y).
  Eigen::Matrix3d Rx, Ry, Rz, P;
  Rx << 1, 0, 0, 0, std::cos(rx), -std::sin(rx), 0, std::sin(rx), std::cos(rx);
  Ry << std::cos(ry), 0, std::sin(ry), 0, 1, 0, -std::sin(ry), 0, std::cos(ry);
  Rz << std::cos(rz), -std::sin(rz), 0, std::sin(rz), std::cos(rz), 0, 0, 0, 1;
  P << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  Eigen::Matrix4d H = Eigen::Matrix4d::Identity(), P4 = Eigen::Matrix4d::Identity();
  H.topLeftCorner<3, 3>() = Rz * Ry * Rx;
  H.topRightCorner<3, 1>() = t;
  P4.topLeftCorner<3, 3>() = P;
  const Eigen::Matrix4d expected = P4.transpose() * H.inverse() * P4;
  const Rigid3d d = DeltaFromCmrnetRow(t, {rx, ry, rz});
  EXPECT_LT((d.ToMatrix4x4() - expected).cwiseAbs().maxCoeff(), kExact);
  const Rigid3d gt = Rigid3d::FromEulerXYZ({0.3, -1.2, 2.0}, {10, -3, 40});
  const PoseError e = ComputePoseError(d * gt, gt);
  EXPECT_NEAR(e.translation_m, t.norm(), kExact);
  EXPECT_NEAR(e.rotation_deg, Eigen::AngleAxisd(Rz * Ry * Rx).angle() * 180.0 / M_PI, 1e-9);
}

TEST(CmrnetPerturbation, TheFileIsReadWithItsHeaderAndBadRowsNameTheLine) {
  test::TempDir dir;
  test::WriteText(dir / "rt.csv", "id,tx,ty,tz,rx,ry,rz\r\n0,1,0,0,0,0,0\r\n7,0,0,0.5,0,0,0.1\r\n");
  const auto p = ReadPerturbations(dir / "rt.csv");
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[1].frame, 7u);
  EXPECT_LT((p[0].delta.translation - Eigen::Vector3d(0, 0, -1)).norm(), kExact);
  test::WriteText(dir / "bad.csv", "id,tx,ty,tz,rx,ry,rz\n0,1,0,0,0,0\n");
  try {
    ReadPerturbations(dir / "bad.csv");
    ADD_FAILURE() << "no error";
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:2: expected 7"), std::string::npos) << e.what();
  }
}

// The shipped fixed perturbations of KITTI-00 (data/kitti00, published with GCMLoc): each row's
// initial error is its translation norm and Euler rotation angle, as CMRNet's evaluation prints.
TEST(CmrnetPerturbation, EveryShippedRowStartsAtItsOwnNormAndAngle) {
  for (const char* name : {"test_RT_seq00_10.00_2.00.csv", "test_RT_seq00_0.50_0.30.csv"}) {
    const std::string path = std::string(LHMAP_SOURCE_DIR) + "/data/kitti00/" + name;
    const std::vector<std::string> lines = SplitLines(ReadTextFile(path));
    const auto p = ReadPerturbations(path);
    ASSERT_EQ(p.size(), 4541u) << name;
    const Rigid3d gt = Rigid3d::FromEulerXYZ({0.02, 1.1, -0.01}, {120, 2, -35});
    for (size_t i = 0; i < p.size(); ++i) {
      std::vector<double> v;
      std::string spaced = lines[i + 1];
      std::replace(spaced.begin(), spaced.end(), ',', ' ');
      ASSERT_TRUE(ParseNumbers(spaced, &v));
      ASSERT_EQ(p[i].frame, static_cast<size_t>(v[0]));
      const Eigen::Matrix3d r = (Eigen::AngleAxisd(v[6], Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(v[5], Eigen::Vector3d::UnitY()) *
                                 Eigen::AngleAxisd(v[4], Eigen::Vector3d::UnitX()))
                                    .toRotationMatrix();
      const PoseError e = ComputePoseError(p[i].delta * gt, gt);
      ASSERT_NEAR(e.translation_m, Eigen::Vector3d(v[1], v[2], v[3]).norm(), 1e-6) << name << i;
      ASSERT_NEAR(e.rotation_deg, Eigen::AngleAxisd(r).angle() * 180.0 / M_PI, 1e-6) << name << i;
    }
  }
}

}  // namespace
}  // namespace lhmap
