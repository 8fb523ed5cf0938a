// Seeded initial-pose perturbations of the evaluation protocol (docs/conventions.md).
#pragma once

#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "lhmap/core/geometry.h"

namespace lhmap {

/// Uniform noise per axis: translation in [-max_t_m, max_t_m] and Euler XYZ angles in
/// [-max_r_deg, max_r_deg], in the camera frame.
/// The returned delta is applied on the left: init_cam_from_map = delta * gt_cam_from_map.
/// CMRNet caps the LiDAR-frame vertical offset at +1 m; in the camera frame (y down) that is
/// dt_y >= -vertical_cap_m.
Rigid3d SamplePerturbation(std::mt19937_64& rng, double max_t_m, double max_r_deg,
                           double vertical_cap_m = 1.0);

/// Parses "T_M,R_DEG" (e.g. "0.3,1.5"); throws std::invalid_argument naming the text.
void ParsePerturbation(const std::string& text, double* max_t_m, double* max_r_deg);

/// One frame's initial-pose perturbation: init_cam_from_map = delta * gt_cam_from_map.
struct FramePerturbation {
  size_t frame = 0;
  Rigid3d delta;
};

/// Frames first, first + step, ... (count of them, or to the end for count < 0) of a sequence of
/// `size` frames; throws std::invalid_argument for an empty selection.
std::vector<size_t> SelectFrames(size_t size, int first, int count, int step);

/// Draws one perturbation per frame from one seeded stream, in the order given (every command's
/// sampler: a frame's draw depends on the seed and its place in the list alone).
std::vector<FramePerturbation> SamplePerturbations(const std::vector<size_t>& frames, uint64_t seed,
                                                   double max_t_m, double max_r_deg);

/// The perturbation file (docs/conventions.md, "Perturbation files"): CSV with a header line
/// `frame,tx_m,ty_m,tz_m,qx,qy,qz,qw` after `#` comment lines, 17 significant digits so that a
/// rerun reproduces the poses exactly. Written atomically.
void WritePerturbations(const std::string& path, const std::vector<FramePerturbation>& list,
                        const std::string& comment);
/// Reads a perturbation file in either format, told apart by its header: lhmap's own (above) or
/// CMRNet's `test_RT` (`id,tx,ty,tz,rx,ry,rz`, metres and radians; each row becomes
/// DeltaFromCmrnetRow, its id the frame). Throws FileError naming the file and line for a missing
/// header, a wrong field count, a non-finite number, a quaternion far from unit norm or a
/// repeated frame.
std::vector<FramePerturbation> ReadPerturbations(const std::string& path);

/// A row of CMRNet's `test_RT` file as this project's delta (docs/conventions.md, "CMRNet's
/// perturbation files"): CMRNet builds H = [Rz(rz) Ry(ry) Rx(rx) | t] and moves the local map,
/// stored in camera 2's axes reordered as (z, x, y), by inverse(H); so
/// delta = P^T * inverse(H) * P with P the reordering. |delta's translation| = |t| and
/// delta's rotation angle is that of H, CMRNet's initial error of the row.
Rigid3d DeltaFromCmrnetRow(const Eigen::Vector3d& t, const Eigen::Vector3d& euler_xyz_rad);

}  // namespace lhmap
