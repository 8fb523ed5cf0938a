#include "lhmap/pipeline/frames.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "lhmap/core/enum_names.h"
#include "lhmap/core/io.h"
#include "lhmap/core/progress.h"
#include "lhmap/pipeline/statistics.h"

namespace lhmap::pipeline {

std::vector<FrameRun> LocalizeFrames(Localizer& localizer, const KittiSequence& sequence,
                                     const std::vector<FramePerturbation>& perturbations,
                                     const std::string& label, bool progress, bool grey_images) {
  if (!sequence.has_poses()) {
    throw std::invalid_argument("sequence " + sequence.sequence() +
                                " has no ground-truth poses to perturb");
  }
  for (const FramePerturbation& p : perturbations) {
    if (p.frame >= sequence.size()) {
      throw std::out_of_range("frame " + std::to_string(p.frame) + " is past the end of sequence " +
                              sequence.sequence() + " (" + std::to_string(sequence.size()) +
                              " frames)");
    }
  }
  std::vector<FrameRun> runs;
  ProgressBar bar(label, perturbations.size(), progress);
  std::vector<double> t_err;
  for (const FramePerturbation& p : perturbations) {
    FrameRun run;
    run.frame = p.frame;
    run.gt_cam_from_map = sequence.Cam2FromMap(p.frame);
    run.init_cam_from_map = p.delta * run.gt_cam_from_map;
    cv::Mat image = sequence.ReadImage(p.frame);
    if (grey_images) image = cv::Mat(image.size(), image.type(), cv::Scalar::all(128));
    run.result = localizer.Localize(image, sequence.camera2(), run.init_cam_from_map);
    t_err.push_back(ComputePoseError(run.result.cam_from_map, run.gt_cam_from_map).translation_m);
    runs.push_back(std::move(run));
    char median[32];
    std::snprintf(median, sizeof(median), "median %.3f m", Quantile(t_err, 0.5));
    bar.Update(runs.size(), median);
  }
  bar.Finish();
  return runs;
}

Rigid3d PoseAfter(const FrameRun& run, int pass) {
  if (pass == 0) return run.init_cam_from_map;
  const auto& passes = run.result.passes;
  if (passes.empty()) return run.init_cam_from_map;
  return passes[std::min<size_t>(pass, passes.size()) - 1].cam_from_map;
}

void WriteEstimatedPoses(const std::string& path, const KittiSequence& sequence,
                         const std::vector<FrameRun>& runs) {
  const Rigid3d cam2_from_cam0 = sequence.calibration().Cam2FromCam0();
  std::vector<Rigid3d> map_from_cam0;
  for (const FrameRun& r : runs)
    map_from_cam0.push_back(r.result.cam_from_map.Inverse() * cam2_from_cam0);
  WriteKittiPoses(path, map_from_cam0);
}

void WriteErrorsCsv(const std::string& path, const std::vector<FrameRun>& runs) {
  std::string csv =
      "frame,pass,translation_error_m,rotation_error_deg,success,mlp_translation_error_m,"
      "mlp_rotation_error_deg,correspondences,inliers,held,forward_shift_m,ground_snapped,reason\n";
  for (const FrameRun& r : runs) {
    std::string reason = r.result.reason;
    std::replace(reason.begin(), reason.end(), ',', ';');
    for (size_t pass = 0; pass <= r.result.passes.size(); ++pass) {
      const PoseError e = ComputePoseError(PoseAfter(r, static_cast<int>(pass)), r.gt_cam_from_map);
      char buf[256];
      std::snprintf(buf, sizeof(buf), "%zu,%zu,%.6f,%.6f,%d,", r.frame, pass, e.translation_m,
                    e.rotation_deg, r.result.success ? 1 : 0);
      csv += buf;
      if (pass == 0) {  // the initial pose: no network, no solve
        csv += ",,,,,,,";
      } else {
        const PassResult& p = r.result.passes[pass - 1];
        const PoseError mlp = ComputePoseError(p.mlp_cam_from_map, r.gt_cam_from_map);
        std::snprintf(buf, sizeof(buf), "%.6f,%.6f,%d,%d,%d,", mlp.translation_m, mlp.rotation_deg,
                      p.correspondences, p.inliers, p.held ? 1 : 0);
        csv += buf;
        if (p.forward_searched) {
          std::snprintf(buf, sizeof(buf), "%.3f", p.forward_shift_m);
          csv += buf;
        }
        csv += ",";
        if (p.ground_ran) csv += p.ground_snapped ? "1" : "0";
        csv += ",";
      }
      csv += reason + "\n";
    }
  }
  WriteTextFileAtomically(path, csv);
}

void WriteCovariancesCsv(const std::string& path, const std::vector<FrameRun>& runs) {
  std::string csv = "frame,status,success,nees";
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) csv += ",c" + std::to_string(i) + std::to_string(j);
  }
  csv += "\n";
  for (const FrameRun& r : runs) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), "%zu,%s,%d,", r.frame, EnumToString(r.result.status).c_str(),
                  r.result.success ? 1 : 0);
    csv += buf;
    const double nees = FrameNees(r);
    if (std::isfinite(nees)) {
      std::snprintf(buf, sizeof(buf), "%.4f", nees);
      csv += buf;
    }
    for (int k = 0; k < 36; ++k) {
      std::snprintf(buf, sizeof(buf), ",%.9g", r.result.covariance(k / 6, k % 6));
      csv += buf;
    }
    csv += "\n";
  }
  WriteTextFileAtomically(path, csv);
}

}  // namespace lhmap::pipeline
