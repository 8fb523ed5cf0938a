// A scripted pose network for the pipeline's tests (no LibTorch): call k of Run returns the MLP
// correction and a flow that the script's step k names, and every call is recorded.
#pragma once

#include <memory>
#include <random>
#include <vector>

#include "lhmap/core/camera.h"
#include "lhmap/core/pose_network.h"

namespace lhmap::test {

/// What the fake network answers on one call.
struct ScriptedStep {
  /// The MLP's correction: the pass's MLP pose is this * the pose the depth was projected at.
  Rigid3d mlp_correction;
  /// The flow moves every projected point as this correction would (a solve of it lands at
  /// flow_correction * the projection's pose).
  Rigid3d flow_correction;
  /// This share of the pixels get a flow 40-80 px off instead (outliers).
  double outlier_fraction = 0.0;
};

/// One recorded call.
struct RecordedCall {
  PoseQuery query;
  int occupied_pixels = 0;
};

/// Everything the fakes of one source saw.
struct FakeNetworkLog {
  std::vector<std::string> loaded;  // checkpoints, in load order
  std::vector<cv::Mat> images;      // SetImage inputs, in order
  std::vector<RecordedCall> calls;  // Run calls, in order (over all networks of the source)
  std::vector<int> call_network;    // per call: the index in `loaded` of the network that ran
};

/// A source of fakes: each network answers step min(k, last) of `script` on the source's k-th
/// Run call (counted over all its networks, so that a per-pass network sees its passes' steps).
/// `camera`: the intrinsics of the network's input (the localizer's scaled camera).
PoseNetworkSource FakeNetworks(const PinholeCamera& camera, std::vector<ScriptedStep> script,
                               std::shared_ptr<FakeNetworkLog> log, bool has_coarse_level = true);

}  // namespace lhmap::test
