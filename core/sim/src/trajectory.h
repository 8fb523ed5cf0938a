// The simulated drive (private to lhmap::sim): a route on the road grid, first around one block
// (a loop), then random turns, with a speed profile and the terrain's pitch and roll.
#pragma once

#include <vector>

#include "lhmap/core/geometry.h"
#include "lhmap/sim/sim_options.h"
#include "sim_world.h"

namespace lhmap::sim {

struct Trajectory {
  std::vector<Rigid3d> world_from_vehicle;
};

/// `frames` poses of the vehicle at o.frame_rate_hz, deterministic in `seed`.
Trajectory PlanTrajectory(const World& world, const SimTrajectoryOptions& o, int frames,
                          uint64_t seed);

}  // namespace lhmap::sim
