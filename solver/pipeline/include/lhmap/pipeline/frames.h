// Localizing the frames of a KITTI-format sequence from perturbed ground-truth poses, and the
// per-frame files (`lhmap localize`, `lhmap evaluate`; docs/localizer.md).
#pragma once

#include <string>
#include <vector>

#include "lhmap/core/kitti.h"
#include "lhmap/core/perturbation.h"
#include "lhmap/pipeline/localizer.h"

namespace lhmap::pipeline {

/// One localized frame.
struct FrameRun {
  size_t frame = 0;
  Rigid3d gt_cam_from_map, init_cam_from_map;
  LocalizationResult result;
};

/// Localizes every frame of `perturbations` from delta * ground truth (the sequence needs poses).
/// Progress on stderr when asked. Frames outside the sequence throw std::out_of_range naming them.
/// With `grey_images` every camera image is replaced by a uniform grey one (128) of the same size:
/// what is left is what the localizer gets from the map and the prior alone.
std::vector<FrameRun> LocalizeFrames(Localizer& localizer, const KittiSequence& sequence,
                                     const std::vector<FramePerturbation>& perturbations,
                                     const std::string& label, bool progress,
                                     bool grey_images = false);

/// The estimate after pass `pass` (0: the initial pose); a run that stopped early keeps its last.
Rigid3d PoseAfter(const FrameRun& run, int pass);

/// Writes estimated poses (map_from_cam0, KITTI poses format, one line per run) atomically.
void WriteEstimatedPoses(const std::string& path, const KittiSequence& sequence,
                         const std::vector<FrameRun>& runs);
/// Per frame and pass: frame,pass,translation_error_m,rotation_error_deg,success,
/// mlp_translation_error_m,mlp_rotation_error_deg,correspondences,inliers,held,forward_shift_m,
/// ground_snapped,reason (pass 0 is the initial pose and leaves the pass's columns empty;
/// forward_shift_m only on the pass the forward search ran before; ground_snapped only on a pass
/// the ground step ran after: 1 where it set the estimate's height and tilt, 0 where it found no
/// road plane; success and reason are the frame's).
/// Written atomically.
void WriteErrorsCsv(const std::string& path, const std::vector<FrameRun>& runs);
/// Per frame: frame,status,success,nees,c00,...,c55: the result's status (its EnumNames name), its
/// success flag, the NEES of its final estimate against the ground truth (statistics.h; empty
/// where its covariance is not positive definite, e.g. a run that stopped early) and its 6x6
/// covariance row by row (cij: row i, column j), in the tangent of docs/conventions.md of
/// cam_from_map for camera 2 ([rx ry rz] rad, then [tx ty tz] m). Written atomically.
void WriteCovariancesCsv(const std::string& path, const std::vector<FrameRun>& runs);

}  // namespace lhmap::pipeline
