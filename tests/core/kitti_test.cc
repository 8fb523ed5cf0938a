#include "lhmap/core/kitti.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <random>

#include "lhmap/core/io.h"
#include "test_util.h"

namespace lhmap {
namespace {
namespace fs = std::filesystem;
using test::TempDir;
using test::WriteText;

// Hand-computed from sequence 00's P2: t = K^-1 * P2[:, 3] with K upper triangular, so
// t_z = 3.779761e-3, t_y = (-0.1130887 - 185.2157 t_z) / 718.856,
// t_x = (45.38225 - 607.1928 t_z) / 718.856.
constexpr double kCam2OffsetX = 0.059938577872451784;
constexpr double kCam2OffsetY = -0.0011311859112919694;
constexpr double kCam2OffsetZ = 0.003779761;
constexpr double kTol = 1e-12;

// A thrown FileError whose message contains `needle`.
#define EXPECT_FILE_ERROR(statement, needle)                                        \
  do {                                                                              \
    try {                                                                           \
      statement;                                                                    \
      ADD_FAILURE() << "expected FileError containing '" << (needle) << "'";        \
    } catch (const FileError& e) {                                                  \
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what(); \
    }                                                                               \
  } while (0)

TEST(KittiCalibration, Cam2FromVeloUsesTheFullOffset) {
  TempDir dir;
  WriteText(dir / "calib.txt", test::kKitti00Calib);
  const KittiCalibration calib = ReadKittiCalibration(dir / "calib.txt");
  const Rigid3d cam2_from_cam0 = calib.Cam2FromCam0();
  EXPECT_NEAR(cam2_from_cam0.translation.x(), kCam2OffsetX, kTol);
  EXPECT_NEAR(cam2_from_cam0.translation.y(), kCam2OffsetY, kTol);
  EXPECT_NEAR(cam2_from_cam0.translation.z(), kCam2OffsetZ, kTol);
  const Matrix3x4d m = calib.Cam2FromVeloMatrix();
  EXPECT_NEAR(m(0, 3), -1.198459927713e-02 + kCam2OffsetX, kTol);
  EXPECT_NEAR(m(1, 3), -5.403984729748e-02 + kCam2OffsetY, kTol);
  EXPECT_NEAR(m(2, 3), -2.921968648686e-01 + kCam2OffsetZ, kTol);
  EXPECT_NEAR(m(0, 1), -9.999672484946e-01, kTol);
  // The projected (orthonormal) transform agrees with the raw one to KITTI's ~1e-6.
  EXPECT_LT((calib.Cam2FromVelo().ToMatrix3x4() - m).cwiseAbs().maxCoeff(), 1e-5);
  // A Velodyne point 10 m ahead lands in front of camera 2, near the image centre row.
  const Eigen::Vector3d p = calib.Cam2FromVelo() * Eigen::Vector3d(10, 0, 0);
  EXPECT_NEAR(p.z(), 10.0 - 0.29, 0.05);
}

TEST(KittiCalibration, AcceptsCrLfAndExtraKeys) {
  TempDir dir;
  std::string text = test::kKitti00Calib;
  std::string crlf;
  for (char c : text) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  WriteText(dir / "calib.txt", "R_rect: 1 0 0 0 1 0 0 0 1\r\n" + crlf);
  const KittiCalibration calib = ReadKittiCalibration(dir / "calib.txt");
  EXPECT_NEAR(calib.Cam2FromCam0().translation.x(), kCam2OffsetX, kTol);
}

TEST(KittiCalibration, BadFilesNameFileAndLine) {
  TempDir dir;
  EXPECT_FILE_ERROR(ReadKittiCalibration(dir / "missing.txt"), "missing.txt: cannot open");
  std::string no_tr = test::kKitti00Calib;
  no_tr = no_tr.substr(0, no_tr.find("Tr:"));
  WriteText(dir / "no_tr.txt", no_tr);
  EXPECT_FILE_ERROR(ReadKittiCalibration(dir / "no_tr.txt"), "no 'Tr:' line");
  std::string short_p2 = test::kKitti00Calib;
  short_p2.replace(short_p2.find("P2: 7.188560000000e+02 "), 23, "P2: ");
  WriteText(dir / "short.txt", short_p2);
  EXPECT_FILE_ERROR(ReadKittiCalibration(dir / "short.txt"), "short.txt:3: 'P2' needs 12 numbers");
  WriteText(dir / "garbage.txt", "P0: 1 2 x\n");
  EXPECT_FILE_ERROR(ReadKittiCalibration(dir / "garbage.txt"), "garbage.txt:1:");
}

TEST(KittiPoses, ParsesAndRejectsBadLines) {
  TempDir dir;
  WriteText(dir / "ok.txt", "1 0 0 0 0 1 0 0 0 0 1 0\r\n1 0 0 1 0 1 0 2 0 0 1 3\r\n\r\n");
  const std::vector<Rigid3d> poses = ReadKittiPoses(dir / "ok.txt");
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_NEAR((poses[1].translation - Eigen::Vector3d(1, 2, 3)).norm(), 0.0, kTol);
  WriteText(dir / "eleven.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n");
  EXPECT_FILE_ERROR(ReadKittiPoses(dir / "eleven.txt"), "eleven.txt:2: expected 12 numbers");
  WriteText(dir / "nan.txt", "1 0 0 nan 0 1 0 0 0 0 1 0\n");
  EXPECT_FILE_ERROR(ReadKittiPoses(dir / "nan.txt"), "nan.txt:1:");
  WriteText(dir / "gap.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n\n1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_FILE_ERROR(ReadKittiPoses(dir / "gap.txt"), "gap.txt:2: empty line");
  WriteText(dir / "scaled.txt", "2 0 0 0 0 2 0 0 0 0 2 0\n");
  EXPECT_FILE_ERROR(ReadKittiPoses(dir / "scaled.txt"), "not a rotation");
}

TEST(KittiPoses, WriteReadRoundTrip) {
  TempDir dir;
  std::mt19937_64 rng(3);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 20; ++i) poses.push_back(test::RandomRigid(rng, 500.0));
  WriteKittiPoses(dir / "poses.txt", poses);
  const std::vector<Rigid3d> read = ReadKittiPoses(dir / "poses.txt");
  ASSERT_EQ(read.size(), poses.size());
  for (size_t i = 0; i < poses.size(); ++i) {
    EXPECT_LT(TranslationDistance(read[i], poses[i]), 1e-6);
    EXPECT_LT(RotationAngle(read[i], poses[i]), 1e-8);
  }
}

// CMRNet's LiDAR-SLAM CSV (map_from_velo rows, reference/kitti00): read as map_from_cam0 through
// Tr, told apart from the KITTI format by its header; bad rows name the file and line.
TEST(CmrnetPoses, ReadAsMapFromCam0AndRejectsBadRows) {
  test::TempDir dir;
  std::mt19937_64 rng(3);
  const Rigid3d cam0_from_velo = test::RandomRigid(rng, 1.0);
  std::vector<Rigid3d> map_from_velo;
  std::string csv = "timestamp,x,y,z,qx,qy,qz,qw\r\n";  // CRLF, as LHMap-loc ships them
  for (int i = 0; i < 3; ++i) {
    map_from_velo.push_back(test::RandomRigid(rng, 50.0));
    const Rigid3d& p = map_from_velo.back();
    char row[256];
    std::snprintf(row, sizeof(row), "%06d,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\r\n", i,
                  p.translation.x(), p.translation.y(), p.translation.z(), p.rotation.x(),
                  p.rotation.y(), p.rotation.z(), p.rotation.w());
    csv += row;
  }
  test::WriteText(dir / "cmrnet.csv", csv);
  constexpr double kSame = 1e-9;
  const std::vector<Rigid3d> read = ReadCmrnetPoses(dir / "cmrnet.csv");
  const std::vector<Rigid3d> cam0 = ReadPosesFile(dir / "cmrnet.csv", cam0_from_velo);
  ASSERT_EQ(read.size(), 3u);
  ASSERT_EQ(cam0.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(TranslationDistance(read[i], map_from_velo[i]), kSame);
    // map_from_cam0 * cam0_from_velo is the row's map_from_velo.
    EXPECT_LT(TranslationDistance(cam0[i] * cam0_from_velo, map_from_velo[i]), kSame);
    EXPECT_LT(ComputePoseError(cam0[i] * cam0_from_velo, map_from_velo[i]).rotation_deg, 1e-7);
  }
  // A KITTI poses file goes through ReadPosesFile unchanged.
  WriteKittiPoses(dir / "kitti.txt", cam0);
  const std::vector<Rigid3d> kitti = ReadPosesFile(dir / "kitti.txt", cam0_from_velo);
  ASSERT_EQ(kitti.size(), 3u);
  EXPECT_LT(TranslationDistance(kitti[2], cam0[2]), 1e-6);
  // WriteCmrnetPoses writes what ReadCmrnetPoses reads back (17 digits), CMRNet's CR LF kept.
  WriteCmrnetPoses(dir / "written.csv", map_from_velo);
  const std::vector<Rigid3d> again = ReadCmrnetPoses(dir / "written.csv");
  ASSERT_EQ(again.size(), 3u);
  EXPECT_LT(TranslationDistance(again[1], map_from_velo[1]), 1e-12);
  EXPECT_LT(again[1].rotation.angularDistance(map_from_velo[1].rotation), 1e-12);
  EXPECT_EQ(ReadTextFile(dir / "written.csv").rfind("timestamp,x,y,z,qx,qy,qz,qw\r\n000000,", 0),
            0u);
  const std::string header = "timestamp,x,y,z,qx,qy,qz,qw\n";
  test::WriteText(dir / "seven.csv", header + "000000,1,2,3,0,0,0\n");
  EXPECT_FILE_ERROR(ReadCmrnetPoses(dir / "seven.csv"), "seven.csv:2: expected 8 comma-separated");
  test::WriteText(dir / "order.csv", header + "000000,1,2,3,0,0,0,1\n000002,1,2,3,0,0,0,1\n");
  EXPECT_FILE_ERROR(ReadCmrnetPoses(dir / "order.csv"),
                    "order.csv:3: expected frame 1, got 000002");
  test::WriteText(dir / "norm.csv", header + "000000,1,2,3,0,0,0,2\n");
  EXPECT_FILE_ERROR(ReadCmrnetPoses(dir / "norm.csv"), "norm.csv:2: the quaternion is not of unit");
  test::WriteText(dir / "header.csv", "time,x,y,z,qx,qy,qz,qw\n");
  EXPECT_FILE_ERROR(ReadCmrnetPoses(dir / "header.csv"), "header.csv:1: expected CMRNet's header");
}

TEST(Velodyne, RoundTripAndBadFiles) {
  TempDir dir;
  LidarScan scan;
  scan.points = {{1, 2, 3}, {-4, 5.5f, -0.25f}};
  scan.reflectance = {0.1f, 0.9f};
  WriteVelodyneBin(dir / "a.bin", scan);
  EXPECT_EQ(fs::file_size(dir / "a.bin"), 32u);
  const LidarScan read = ReadVelodyneBin(dir / "a.bin");
  ASSERT_EQ(read.size(), 2u);
  EXPECT_EQ(read.points[1], scan.points[1]);
  EXPECT_EQ(read.reflectance[1], 0.9f);

  WriteText(dir / "odd.bin", std::string(20, '\0'));
  EXPECT_FILE_ERROR(ReadVelodyneBin(dir / "odd.bin"),
                    "odd.bin: size 20 bytes is not a multiple of 16");
  scan.points[1].y() = std::numeric_limits<float>::quiet_NaN();
  WriteVelodyneBin(dir / "nan.bin", scan);
  EXPECT_FILE_ERROR(ReadVelodyneBin(dir / "nan.bin"), "nan.bin: point 1 has a NaN");
  scan.points[1].y() = std::numeric_limits<float>::infinity();
  WriteVelodyneBin(dir / "inf.bin", scan);
  EXPECT_FILE_ERROR(ReadVelodyneBin(dir / "inf.bin"), "point 1 has a NaN or infinite");
  EXPECT_FILE_ERROR(ReadVelodyneBin(dir / "none.bin"), "none.bin: cannot open");
  WriteText(dir / "empty.bin", "");
  EXPECT_EQ(ReadVelodyneBin(dir / "empty.bin").size(), 0u);
}

TEST(KittiSequence, OpensAFixtureLazily) {
  TempDir dir;
  test::KittiFixtureOptions o;
  o.num_frames = 4;
  o.crlf = true;
  test::WriteKittiFixture(dir.path(), o);
  const KittiSequence seq(dir.path(), "00");
  EXPECT_EQ(seq.size(), 4u);
  EXPECT_TRUE(seq.has_poses());
  EXPECT_EQ(seq.camera2().width, 64);
  EXPECT_EQ(seq.camera2().height, 20);
  EXPECT_NEAR(seq.TrajectoryLength(), 3.0, 1e-9);
  EXPECT_EQ(seq.ReadImage(2).cols, 64);
  EXPECT_EQ(seq.ReadScan(3).size(), 50u);
  // map_from_cam2 = map_from_cam0 * cam2_from_cam0^-1: camera 2 sits at -t in camera 0's frame.
  const Rigid3d map_from_cam2 = seq.MapFromCam2(1);
  EXPECT_NEAR(map_from_cam2.translation.x(), -kCam2OffsetX, 1e-6);
  EXPECT_NEAR(map_from_cam2.translation.z(), 1.0 - kCam2OffsetZ, 1e-6);
  const Rigid3d map_from_velo = seq.MapFromVelo(1);
  EXPECT_LT(
      TranslationDistance(map_from_velo, seq.MapFromCam0(1) * seq.calibration().cam0_from_velo),
      1e-12);
  EXPECT_THROW(seq.ReadImage(4), std::out_of_range);
}

TEST(KittiSequence, SequencesOfDifferentImageSizes) {
  TempDir dir;
  test::KittiFixtureOptions a;
  a.sequence = "00";
  a.width = 62;
  a.height = 19;
  test::WriteKittiFixture(dir.path(), a);
  test::KittiFixtureOptions b = a;
  b.sequence = "05";
  b.width = 61;
  b.height = 18;
  test::WriteKittiFixture(dir.path(), b);
  EXPECT_EQ(KittiSequence(dir.path(), "00").camera2().width, 62);
  EXPECT_EQ(KittiSequence(dir.path(), "05").camera2().width, 61);
  EXPECT_EQ(KittiSequence(dir.path(), "05").camera2().height, 18);
}

TEST(KittiSequence, WithoutPosesLikeSequences11To21) {
  TempDir dir;
  test::KittiFixtureOptions o;
  o.sequence = "11";
  o.write_poses = false;
  test::WriteKittiFixture(dir.path(), o);
  const KittiSequence seq(dir.path(), "11");
  EXPECT_FALSE(seq.has_poses());
  EXPECT_THROW(seq.MapFromCam0(0), std::logic_error);
  EXPECT_EQ(seq.TrajectoryLength(), 0.0);
}

TEST(KittiSequence, MissingAndInconsistentFilesNameTheFile) {
  TempDir dir;
  EXPECT_FILE_ERROR(KittiSequence(dir / "nope", "00"), "nope: dataset root folder not found");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "sequences: sequences folder not found");
  test::WriteKittiFixture(dir.path(), {});
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "01"), "01: sequence folder not found");
  const fs::path seq = fs::path(dir.path()) / "sequences" / "00";

  fs::remove(seq / "velodyne" / "000002.bin");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "3 images in image_2 but 2 scans");
  test::WriteKittiFixture(dir.path(), {});
  WriteText(dir / "poses/00.txt", "1 0 0 0 0 1 0 0 0 0 1 0\n");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "but 1 poses in");
  WriteText(dir / "poses/00.txt", "");  // an empty poses file is not "no poses"
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "but 0 poses in");
  test::WriteKittiFixture(dir.path(), {});
  WriteText((seq / "times.txt").string(), "0\n0.1\n");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "but 2 timestamps");
  test::WriteKittiFixture(dir.path(), {});
  fs::remove(seq / "calib.txt");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "calib.txt: calib.txt not found");
  test::WriteKittiFixture(dir.path(), {});
  fs::remove_all(seq / "image_2");
  EXPECT_FILE_ERROR(KittiSequence(dir.path(), "00"), "image_2: image_2 folder not found");
  test::WriteKittiFixture(dir.path(), {});
  WriteText((seq / "image_2" / "000001.png").string(), "not a png");
  const KittiSequence broken(dir.path(), "00");
  EXPECT_FILE_ERROR(broken.ReadImage(1), "000001.png: cannot decode image");
  cv::imwrite((seq / "image_2" / "000001.png").string(), cv::Mat::zeros(5, 5, CV_8UC3));
  EXPECT_FILE_ERROR(broken.ReadImage(1), "image is 5x5 but the sequence's first image is 64x20");
}

}  // namespace
}  // namespace lhmap
