// Seeded initial-pose perturbations of the evaluation protocol (docs/conventions.md).
#pragma once

#include <cstdint>
#include <random>
#include <string>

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

}  // namespace lhmap
