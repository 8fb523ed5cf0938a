// PoseNet behind lhmap's plain-data network interface (lhmap/core/pose_network.h): what the
// localizer runs. No LibTorch types in this header.
#pragma once

#include "lhmap/core/pose_network.h"
#include "lhmap/nn/pose_net_options.h"
#include "lhmap/nn/runtime.h"

namespace lhmap::nn {

/// PoseNets of architecture `network` on the runtime's device (set up here: threads, device);
/// each load reads a checkpoint (lhmap::FileError naming a bad one). Throws std::invalid_argument
/// for invalid options or a CUDA device that is asked for and absent.
PoseNetworkSource TorchPoseNetworks(const PoseNetOptions& network,
                                    const TorchRuntimeOptions& runtime);

}  // namespace lhmap::nn
