#include "lhmap/core/kitti.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

namespace lhmap {
namespace fs = std::filesystem;
namespace {

std::string Where(const std::string& path, size_t line_index) {
  return path + ":" + std::to_string(line_index + 1);
}

Matrix3x4d ToMatrix3x4(const std::vector<double>& v) {
  Matrix3x4d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = v[4 * r + c];
  return m;
}

bool AllFinite(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

bool IsBlank(const std::string& line) { return line.find_first_not_of(" \t") == std::string::npos; }

// Lines of a file with one record per line: trailing blank lines are dropped, inner blank lines
// are an error.
std::vector<std::string> RecordLines(const std::string& path) {
  std::vector<std::string> lines = SplitLines(ReadTextFile(path));
  while (!lines.empty() && IsBlank(lines.back())) lines.pop_back();
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsBlank(lines[i])) throw FileError(Where(path, i) + ": empty line inside the file");
  }
  return lines;
}

void RequireDirectory(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_directory(path, ec)) throw FileError(path + ": " + what + " folder not found");
}

void RequireFile(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw FileError(path + ": " + what + " not found");
}

std::vector<std::string> ListFiles(const std::string& dir, const std::string& extension) {
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == extension) {
      files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

Rigid3d KittiCalibration::Cam2FromCam0() const {
  const Eigen::Matrix3d k = p2.leftCols<3>();
  const Eigen::Vector3d offset = k.inverse() * p2.col(3);
  return Rigid3d(Eigen::Quaterniond::Identity(), offset);
}

Matrix3x4d KittiCalibration::Cam2FromVeloMatrix() const {
  Matrix3x4d m = tr;
  m.col(3) += Cam2FromCam0().translation;
  return m;
}

KittiCalibration ReadKittiCalibration(const std::string& path) {
  const std::vector<std::string> lines = SplitLines(ReadTextFile(path));
  std::map<std::string, std::pair<std::vector<double>, size_t>> entries;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (IsBlank(lines[i])) continue;
    const auto colon = lines[i].find(':');
    if (colon == std::string::npos) {
      throw FileError(Where(path, i) + ": expected 'KEY: numbers', got '" + lines[i] + "'");
    }
    std::string key = lines[i].substr(0, colon);
    key.erase(0, key.find_first_not_of(" \t"));
    std::vector<double> numbers;
    if (!ParseNumbers(lines[i].substr(colon + 1), &numbers)) {
      throw FileError(Where(path, i) + ": '" + key + "' has a value that is not a number");
    }
    if (key == "Tr_velo_to_cam") key = "Tr";
    entries[key] = {numbers, i};
  }
  KittiCalibration calib;
  const std::pair<const char*, Matrix3x4d*> required[] = {
      {"P0", &calib.p0}, {"P1", &calib.p1}, {"P2", &calib.p2}, {"P3", &calib.p3}};
  auto get = [&](const std::string& key) {
    const auto it = entries.find(key);
    if (it == entries.end()) {
      throw FileError(path + ": no '" + key +
                      ":' line (a KITTI odometry calib.txt has P0..P3 and Tr)");
    }
    const auto& [numbers, line] = it->second;
    if (numbers.size() != 12) {
      throw FileError(Where(path, line) + ": '" + key + "' needs 12 numbers (3x4 row-major), got " +
                      std::to_string(numbers.size()));
    }
    if (!AllFinite(numbers)) throw FileError(Where(path, line) + ": '" + key + "' is not finite");
    return ToMatrix3x4(numbers);
  };
  for (const auto& [key, matrix] : required) *matrix = get(key);
  calib.tr = get("Tr");
  if (std::abs(calib.tr.leftCols<3>().determinant() - 1.0) > 1e-2) {
    throw FileError(Where(path, entries["Tr"].second) + ": 'Tr' is not a rigid transform");
  }
  calib.cam0_from_velo = Rigid3d::FromMatrix3x4(calib.tr);
  try {
    PinholeCamera::FromProjectionMatrix(calib.p2, 1, 1);
  } catch (const std::invalid_argument& e) {
    throw FileError(path + ": P2: " + e.what());
  }
  return calib;
}

std::vector<Rigid3d> ReadKittiPoses(const std::string& path) {
  const std::vector<std::string> lines = RecordLines(path);
  std::vector<Rigid3d> poses;
  poses.reserve(lines.size());
  std::vector<double> numbers;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!ParseNumbers(lines[i], &numbers)) {
      throw FileError(Where(path, i) + ": a value is not a number");
    }
    if (numbers.size() != 12) {
      throw FileError(Where(path, i) + ": expected 12 numbers (3x4 row-major map_from_cam0), got " +
                      std::to_string(numbers.size()));
    }
    if (!AllFinite(numbers)) throw FileError(Where(path, i) + ": pose has NaN or infinite values");
    const Matrix3x4d m = ToMatrix3x4(numbers);
    const double det = m.leftCols<3>().determinant();
    if (std::abs(det - 1.0) > 1e-2) {
      throw FileError(Where(path, i) + ": the 3x3 part is not a rotation (determinant " +
                      std::to_string(det) + ")");
    }
    poses.push_back(Rigid3d::FromMatrix3x4(m));
  }
  return poses;
}

namespace {
constexpr char kCmrnetPosesHeader[] = "timestamp,x,y,z,qx,qy,qz,qw";
}  // namespace

std::vector<Rigid3d> ReadCmrnetPoses(const std::string& path) {
  const std::vector<std::string> lines = RecordLines(path);
  if (lines.empty() || lines[0] != kCmrnetPosesHeader) {
    throw FileError(path + ":1: expected CMRNet's header '" + kCmrnetPosesHeader + "'");
  }
  std::vector<Rigid3d> poses;
  poses.reserve(lines.size() - 1);
  std::vector<double> numbers;
  for (size_t i = 1; i < lines.size(); ++i) {
    if (!ParseCommaSeparatedNumbers(lines[i], &numbers) || numbers.size() != 8) {
      throw FileError(Where(path, i) +
                      ": expected 8 comma-separated numbers (frame,x,y,z,qx,qy,qz,qw)");
    }
    if (!AllFinite(numbers)) throw FileError(Where(path, i) + ": NaN or infinite value");
    if (numbers[0] != static_cast<double>(i - 1)) {
      throw FileError(Where(path, i) + ": expected frame " + std::to_string(i - 1) + ", got " +
                      lines[i].substr(0, lines[i].find(',')));
    }
    const Eigen::Quaterniond q(numbers[7], numbers[4], numbers[5], numbers[6]);  // w, x, y, z
    if (std::abs(q.norm() - 1.0) > 1e-3) {
      throw FileError(Where(path, i) + ": the quaternion is not of unit norm (" +
                      std::to_string(q.norm()) + ")");
    }
    poses.emplace_back(q.normalized(), Eigen::Vector3d(numbers[1], numbers[2], numbers[3]));
  }
  return poses;
}

std::vector<Rigid3d> ReadPosesFile(const std::string& path, const Rigid3d& cam0_from_velo) {
  const std::vector<std::string> lines = RecordLines(path);
  if (lines.empty() || lines[0].rfind("timestamp,", 0) != 0) return ReadKittiPoses(path);
  std::vector<Rigid3d> map_from_cam0 = ReadCmrnetPoses(path);
  const Rigid3d velo_from_cam0 = cam0_from_velo.Inverse();
  for (Rigid3d& p : map_from_cam0) p = p * velo_from_cam0;
  return map_from_cam0;
}

void WriteKittiPoses(const std::string& path, const std::vector<Rigid3d>& map_from_cam0) {
  std::string out;
  char buf[64];
  for (const Rigid3d& pose : map_from_cam0) {
    const Matrix3x4d m = pose.ToMatrix3x4();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buf, sizeof(buf), (r == 0 && c == 0) ? "%.9e" : " %.9e", m(r, c));
        out += buf;
      }
    }
    out += '\n';
  }
  WriteTextFileAtomically(path, out);
}

void WriteCmrnetPoses(const std::string& path, const std::vector<Rigid3d>& map_from_velo) {
  std::string out = "timestamp,x,y,z,qx,qy,qz,qw\r\n";
  char buf[256];
  for (size_t i = 0; i < map_from_velo.size(); ++i) {
    const Eigen::Vector3d& t = map_from_velo[i].translation;
    const Eigen::Quaterniond& q = map_from_velo[i].rotation;
    std::snprintf(buf, sizeof(buf), "%06zu,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\r\n", i, t.x(),
                  t.y(), t.z(), q.x(), q.y(), q.z(), q.w());
    out += buf;
  }
  WriteTextFileAtomically(path, out);
}

std::vector<double> ReadKittiTimes(const std::string& path) {
  const std::vector<std::string> lines = RecordLines(path);
  std::vector<double> times;
  std::vector<double> numbers;
  for (size_t i = 0; i < lines.size(); ++i) {
    if (!ParseNumbers(lines[i], &numbers) || numbers.size() != 1 || !std::isfinite(numbers[0])) {
      throw FileError(Where(path, i) + ": expected one timestamp in seconds, got '" + lines[i] +
                      "'");
    }
    times.push_back(numbers[0]);
  }
  return times;
}

LidarScan ReadVelodyneBin(const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw FileError(path + ": cannot open scan (" + std::strerror(errno) + ")");
  const std::streamoff bytes = in.tellg();
  if (bytes % 16 != 0) {
    throw FileError(path + ": size " + std::to_string(bytes) +
                    " bytes is not a multiple of 16 (float32 x, y, z, reflectance records)");
  }
  const size_t count = static_cast<size_t>(bytes / 16);
  std::vector<float> raw(count * 4);
  in.seekg(0);
  if (count > 0 && !in.read(reinterpret_cast<char*>(raw.data()), bytes)) {
    throw FileError(path + ": read failed");
  }
  LidarScan scan;
  scan.points.resize(count);
  scan.reflectance.resize(count);
  for (size_t i = 0; i < count; ++i) {
    const float* r = &raw[4 * i];
    if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2]) ||
        !std::isfinite(r[3])) {
      throw FileError(path + ": point " + std::to_string(i) + " has a NaN or infinite value");
    }
    scan.points[i] = Eigen::Vector3f(r[0], r[1], r[2]);
    scan.reflectance[i] = r[3];
  }
  return scan;
}

void WriteVelodyneBin(const std::string& path, const LidarScan& scan) {
  std::vector<float> raw(scan.size() * 4);
  for (size_t i = 0; i < scan.size(); ++i) {
    raw[4 * i + 0] = scan.points[i].x();
    raw[4 * i + 1] = scan.points[i].y();
    raw[4 * i + 2] = scan.points[i].z();
    raw[4 * i + 3] = i < scan.reflectance.size() ? scan.reflectance[i] : 0.0f;
  }
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out.write(reinterpret_cast<const char*>(raw.data()),
              static_cast<std::streamsize>(raw.size() * sizeof(float)));
    if (!out) throw FileError(path + ": write failed");
  });
}

KittiSequence::KittiSequence(const std::string& root, const std::string& sequence,
                             const std::string& poses_file)
    : root_(root), sequence_(sequence) {
  RequireDirectory(root, "dataset root");
  RequireDirectory((fs::path(root) / "sequences").string(), "sequences");
  sequence_dir_ = (fs::path(root) / "sequences" / sequence).string();
  RequireDirectory(sequence_dir_, "sequence");
  const std::string image_dir = (fs::path(sequence_dir_) / "image_2").string();
  const std::string velo_dir = (fs::path(sequence_dir_) / "velodyne").string();
  RequireDirectory(image_dir, "image_2");
  RequireDirectory(velo_dir, "velodyne");
  const std::string calib_path = (fs::path(sequence_dir_) / "calib.txt").string();
  const std::string times_path = (fs::path(sequence_dir_) / "times.txt").string();
  RequireFile(calib_path, "calib.txt");
  RequireFile(times_path, "times.txt");

  calibration_ = ReadKittiCalibration(calib_path);
  times_ = ReadKittiTimes(times_path);
  image_paths_ = ListFiles(image_dir, ".png");
  scan_paths_ = ListFiles(velo_dir, ".bin");

  // The dataset's poses, or the file given instead (which must exist).
  const std::string poses_path =
      poses_file.empty() ? (fs::path(root) / "poses" / (sequence + ".txt")).string() : poses_file;
  std::error_code ec;
  const bool poses_exist = !poses_file.empty() || fs::exists(poses_path, ec);
  if (poses_exist) {
    map_from_cam0_ = poses_file.empty() ? ReadKittiPoses(poses_path)
                                        : ReadPosesFile(poses_path, calibration_.cam0_from_velo);
  }

  if (image_paths_.empty()) throw FileError(image_dir + ": no .png images");
  auto mismatch = [&](const std::string& what, size_t n) {
    if (n != image_paths_.size()) {
      throw FileError(sequence_dir_ + ": " + std::to_string(image_paths_.size()) +
                      " images in image_2 but " + std::to_string(n) + " " + what);
    }
  };
  mismatch("scans in velodyne", scan_paths_.size());
  mismatch("timestamps in " + times_path, times_.size());
  // A poses file that exists must cover every frame (an empty one too: it is not "no poses").
  if (poses_exist) mismatch("poses in " + poses_path, map_from_cam0_.size());

  const cv::Mat first = cv::imread(image_paths_[0], cv::IMREAD_UNCHANGED);
  if (first.empty()) throw FileError(image_paths_[0] + ": cannot decode image");
  camera2_ = PinholeCamera::FromProjectionMatrix(calibration_.p2, first.cols, first.rows);
}

void KittiSequence::UsePoses(const std::string& path) {
  std::vector<Rigid3d> poses = ReadPosesFile(path, calibration_.cam0_from_velo);
  if (poses.size() != image_paths_.size()) {
    throw FileError(path + ": " + std::to_string(poses.size()) + " poses for sequence " +
                    sequence_ + " of " + std::to_string(image_paths_.size()) + " frames");
  }
  map_from_cam0_ = std::move(poses);
}

void KittiSequence::CheckIndex(size_t index) const {
  if (index >= size()) {
    throw std::out_of_range("frame " + std::to_string(index) + " is out of range: sequence " +
                            sequence_ + " has " + std::to_string(size()) + " frames");
  }
}

const std::string& KittiSequence::image_path(size_t index) const {
  CheckIndex(index);
  return image_paths_[index];
}

const std::string& KittiSequence::scan_path(size_t index) const {
  CheckIndex(index);
  return scan_paths_[index];
}

cv::Mat KittiSequence::ReadImage(size_t index) const {
  const std::string& path = image_path(index);
  const cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) throw FileError(path + ": cannot decode image");
  if (image.cols != camera2_.width || image.rows != camera2_.height) {
    throw FileError(path + ": image is " + std::to_string(image.cols) + "x" +
                    std::to_string(image.rows) + " but the sequence's first image is " +
                    std::to_string(camera2_.width) + "x" + std::to_string(camera2_.height));
  }
  return image;
}

LidarScan KittiSequence::ReadScan(size_t index) const { return ReadVelodyneBin(scan_path(index)); }

Rigid3d KittiSequence::MapFromCam0(size_t index) const {
  if (!has_poses()) {
    throw std::logic_error("sequence " + sequence_ + " has no poses/" + sequence_ + ".txt");
  }
  CheckIndex(index);
  return map_from_cam0_[index];
}

Rigid3d KittiSequence::MapFromCam2(size_t index) const {
  return MapFromCam0(index) * calibration_.Cam2FromCam0().Inverse();
}

Rigid3d KittiSequence::MapFromVelo(size_t index) const {
  return MapFromCam0(index) * calibration_.cam0_from_velo;
}

double KittiSequence::TrajectoryLength() const {
  double length = 0.0;
  for (size_t i = 1; i < map_from_cam0_.size(); ++i) {
    length += TranslationDistance(map_from_cam0_[i - 1], map_from_cam0_[i]);
  }
  return length;
}

}  // namespace lhmap
