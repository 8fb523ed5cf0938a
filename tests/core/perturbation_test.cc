// The evaluation protocol's perturbations and the perturbation file.
#include "lhmap/core/perturbation.h"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace lhmap
