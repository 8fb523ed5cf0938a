// Reader of the KITTI odometry layout (docs/conventions.md, "KITTI odometry layout"):
//   ROOT/sequences/XX/{image_2/NNNNNN.png, velodyne/NNNNNN.bin, calib.txt, times.txt}
//   ROOT/poses/XX.txt (optional: sequences 11-21 have no ground truth)
// Every malformed file raises lhmap::FileError naming the file and, for text files, the line.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/geometry.h"
#include "lhmap/core/io.h"

namespace lhmap {

/// calib.txt of one sequence.
struct KittiCalibration {
  Matrix3x4d p0, p1, p2, p3;  // rectified projection matrices, 3x4 row-major in the file
  Matrix3x4d tr;              // the `Tr:` line as written (cam0_from_velo)
  Rigid3d cam0_from_velo;     // `tr` with its rotation projected onto SO(3)

  /// cam2_from_cam0 = [I | K2^-1 * P2[:, 3]], all three components of the offset.
  Rigid3d Cam2FromCam0() const;
  /// cam2_from_velo = cam2_from_cam0 * Tr.
  Rigid3d Cam2FromVelo() const { return Cam2FromCam0() * cam0_from_velo; }
  /// cam2_from_velo from the file's numbers without re-orthonormalising Tr: what the KITTI devkit
  /// (and numpy on the raw matrices) computes.
  Matrix3x4d Cam2FromVeloMatrix() const;
};

/// Parses calib.txt. Lines are `KEY: 12 numbers`; P0..P3 and Tr are required (`Tr_velo_to_cam` is
/// accepted for Tr); other keys are ignored. CR LF is accepted.
KittiCalibration ReadKittiCalibration(const std::string& path);
/// Parses poses/XX.txt: one 3x4 row-major map_from_cam0 per line, 12 numbers. Blank lines at the
/// end are allowed; a blank line in the middle or a line without exactly 12 finite numbers is an
/// error.
std::vector<Rigid3d> ReadKittiPoses(const std::string& path);
/// Writes poses in the same format (12 numbers per line, %.9e), atomically.
void WriteKittiPoses(const std::string& path, const std::vector<Rigid3d>& map_from_cam0);
/// Parses CMRNet's LiDAR-SLAM pose CSV (docs/conventions.md, "Pose files"): the header
/// `timestamp,x,y,z,qx,qy,qz,qw`, then one row per frame (the frame's name, then map_from_velo:
/// translation, unit quaternion x y z w) in CMRNet's map frame; rows must name frames 0, 1, 2 ...
/// in order. Returns map_from_velo per frame. Errors name the file and line.
std::vector<Rigid3d> ReadCmrnetPoses(const std::string& path);
/// Writes map_from_velo per frame in CMRNet's CSV format (CR LF, as CMRNet ships its files;
/// 17 significant digits, so ReadCmrnetPoses gives the poses back to ~1e-16). Atomically.
void WriteCmrnetPoses(const std::string& path, const std::vector<Rigid3d>& map_from_velo);
/// A pose file of either format, told apart by its first line (CMRNet's header or 12 numbers), as
/// map_from_cam0 per frame: CMRNet's map_from_velo rows become map_from_velo * cam0_from_velo^-1.
std::vector<Rigid3d> ReadPosesFile(const std::string& path, const Rigid3d& cam0_from_velo);
/// Parses times.txt: one timestamp in seconds per line.
std::vector<double> ReadKittiTimes(const std::string& path);

/// A LiDAR scan in the Velodyne frame (x forward, y left, z up), metres.
struct LidarScan {
  std::vector<Eigen::Vector3f> points;
  std::vector<float> reflectance;
  size_t size() const { return points.size(); }
};
/// Reads a velodyne .bin: little-endian float32 (x, y, z, reflectance) records of 16 bytes.
/// Errors: missing file, size not a multiple of 16, a NaN or infinite value (names the point
/// index).
LidarScan ReadVelodyneBin(const std::string& path);
/// Writes a scan in the same format, atomically.
void WriteVelodyneBin(const std::string& path, const LidarScan& scan);

/// One KITTI odometry sequence. Opening reads the calibration, the times, the poses and the file
/// lists, and checks that they agree; images and scans are read lazily by index.
class KittiSequence {
 public:
  /// Throws FileError for a missing folder or file, a malformed text file or different numbers of
  /// images, scans, timestamps and poses. `poses_path` (optional) replaces root/poses/XX.txt, e.g.
  /// poses refined by `lhmap refine-poses` (UsePoses).
  KittiSequence(const std::string& root, const std::string& sequence,
                const std::string& poses_path = "");

  /// Replaces the sequence's poses with a KITTI poses file (map_from_cam0 per frame); throws
  /// FileError naming the file for a missing or malformed file or another number of poses.
  void UsePoses(const std::string& path);

  const std::string& root() const { return root_; }
  const std::string& sequence() const { return sequence_; }
  const std::string& sequence_dir() const { return sequence_dir_; }
  size_t size() const { return image_paths_.size(); }
  const KittiCalibration& calibration() const { return calibration_; }
  /// Camera 2 with the size of this sequence's images (read from the first image).
  const PinholeCamera& camera2() const { return camera2_; }
  bool has_poses() const { return !map_from_cam0_.empty(); }
  const std::vector<double>& times() const { return times_; }
  const std::vector<Rigid3d>& map_from_cam0() const { return map_from_cam0_; }

  const std::string& image_path(size_t index) const;
  const std::string& scan_path(size_t index) const;
  /// Colour image of camera 2 (8-bit BGR); throws FileError if it cannot be decoded or its size
  /// differs from the sequence's.
  cv::Mat ReadImage(size_t index) const;
  LidarScan ReadScan(size_t index) const;

  /// Ground-truth poses; throw std::logic_error without poses and std::out_of_range past the end.
  Rigid3d MapFromCam0(size_t index) const;
  Rigid3d MapFromCam2(size_t index) const;
  Rigid3d MapFromVelo(size_t index) const;
  Rigid3d Cam2FromMap(size_t index) const { return MapFromCam2(index).Inverse(); }

  /// Length of the camera-0 trajectory in metres (sum of distances between consecutive poses, as
  /// the KITTI devkit computes it); 0 without poses.
  double TrajectoryLength() const;

 private:
  void CheckIndex(size_t index) const;

  std::string root_, sequence_, sequence_dir_;
  KittiCalibration calibration_;
  PinholeCamera camera2_;
  std::vector<double> times_;
  std::vector<Rigid3d> map_from_cam0_;
  std::vector<std::string> image_paths_, scan_paths_;
};

}  // namespace lhmap
