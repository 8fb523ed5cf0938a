#include "test_util.h"

#include <unistd.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lhmap/core/config.h"
#include "lhmap/core/kitti.h"
#include "lhmap/sim/simulator.h"

namespace lhmap::test {
namespace fs = std::filesystem;

TempDir::TempDir() {
  static int counter = 0;
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "_" + info->name() : "lhmap";
  path_ = (fs::temp_directory_path() / ("lhmap_test_" + name + "_" + std::to_string(::getpid()) +
                                        "_" + std::to_string(counter++)))
              .string();
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

Rigid3d RandomRigid(std::mt19937_64& rng, double translation_scale) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(-translation_scale, translation_scale);
  const Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return Rigid3d(q.normalized(), Eigen::Vector3d(u(rng), u(rng), u(rng)));
}

Rigid3d FixedSizePerturbation(std::mt19937_64& rng, double distance_m, double angle_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  const Eigen::Vector3d dir = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
  return Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(angle_deg * M_PI / 180.0, axis)),
                 distance_m * dir);
}

const char* const kKitti00Calib =
    "P0: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
    "P1: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.861448000000e+02 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 0.000000000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 0.000000000000e+00\n"
    "P2: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 4.538225000000e+01 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 -1.130887000000e-01 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 3.779761000000e-03\n"
    "P3: 7.188560000000e+02 0.000000000000e+00 6.071928000000e+02 -3.372877000000e+02 "
    "0.000000000000e+00 7.188560000000e+02 1.852157000000e+02 2.369057000000e+00 "
    "0.000000000000e+00 0.000000000000e+00 1.000000000000e+00 4.915215000000e-03\n"
    "Tr: 4.276802385584e-04 -9.999672484946e-01 -8.084491683471e-03 -1.198459927713e-02 "
    "-7.210626507497e-03 8.081198471645e-03 -9.999413164504e-01 -5.403984729748e-02 "
    "9.999738645903e-01 4.859485810390e-04 -7.206933692422e-03 -2.921968648686e-01\n";

SimOptions TinySimOptions(int frames) {
  Config config = Config::FromFile(std::string(LHMAP_SOURCE_DIR) + "/configs/sim/tiny.yaml");
  SimOptions options;
  LoadSimOptions(config, &options);
  config.RejectUnusedSections();
  if (frames > 0) options.frames = {frames};
  return options;
}

void SimulateTiny(const std::string& root, int frames) {
  SimulateDataset(TinySimOptions(frames), root, false);
}

void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::vector<size_t> ShuffledOrder(size_t n, uint64_t seed) {
  std::vector<size_t> order(n);
  for (size_t k = 0; k < n; ++k) order[k] = k;
  std::shuffle(order.begin(), order.end(), std::mt19937_64(seed));
  return order;
}

std::vector<std::string> SplitCsvFields(const std::string& row) {
  std::vector<std::string> fields(1);
  for (const char c : row) {
    if (c == ',') {
      fields.emplace_back();
    } else {
      fields.back() += c;
    }
  }
  return fields;
}

std::vector<Rigid3d> WriteKittiFixture(const std::string& root, const KittiFixtureOptions& o) {
  const fs::path seq = fs::path(root) / "sequences" / o.sequence;
  fs::create_directories(seq / "image_2");
  fs::create_directories(seq / "velodyne");
  fs::create_directories(fs::path(root) / "poses");
  const std::string eol = o.crlf ? "\r\n" : "\n";
  std::string calib = kKitti00Calib;
  if (o.crlf) {
    std::string converted;
    for (char c : calib) converted += c == '\n' ? eol : std::string(1, c);
    calib = converted;
  }
  WriteText((seq / "calib.txt").string(), calib);

  std::string times, poses_text;
  std::vector<Rigid3d> poses;
  std::mt19937_64 rng(7);
  for (int i = 0; i < o.num_frames; ++i) {
    char name[16];
    std::snprintf(name, sizeof(name), "%06d", i);
    cv::Mat image(o.height, o.width, CV_8UC3, cv::Scalar(10 * i, 20, 30));
    cv::imwrite((seq / "image_2" / (std::string(name) + ".png")).string(), image);
    LidarScan scan;
    std::uniform_real_distribution<float> u(-20.0f, 20.0f);
    for (int k = 0; k < o.points_per_scan; ++k) {
      scan.points.emplace_back(u(rng), u(rng), u(rng) * 0.1f);
      scan.reflectance.push_back(0.5f);
    }
    WriteVelodyneBin((seq / "velodyne" / (std::string(name) + ".bin")).string(), scan);
    times += std::to_string(0.1 * i) + eol;
    // A straight drive along camera-0's z axis, 1 m per frame.
    const Rigid3d pose(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.0, 0.0, 1.0 * i));
    poses.push_back(pose);
    const Matrix3x4d m = pose.ToMatrix3x4();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) poses_text += (r + c ? " " : "") + std::to_string(m(r, c));
    poses_text += eol;
  }
  WriteText((seq / "times.txt").string(), times);
  if (o.write_poses)
    WriteText((fs::path(root) / "poses" / (o.sequence + ".txt")).string(), poses_text);
  return poses;
}

}  // namespace lhmap::test
