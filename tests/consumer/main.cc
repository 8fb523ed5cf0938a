// Links lhmap::core and lhmap::solver from an installed lhmap and uses both.
#include <lhmap/core/geometry.h>
#include <lhmap/solver/relocalization_factor.h>

#include <cstdio>

int main() {
  const lhmap::Rigid3d cam_from_map(Eigen::Quaterniond::Identity(), Eigen::Vector3d(1, 2, 3));
  const lhmap::Rigid3d round_trip = cam_from_map * cam_from_map.Inverse();
  ceres::Problem problem;
  lhmap::PoseBlock block = lhmap::ToPoseBlock(cam_from_map.Inverse());
  lhmap::RelocalizationMeasurement m;
  m.cam_from_map = cam_from_map;
  lhmap::AddRelocalizationFactor(&problem, block.data(), m);
  std::printf("consumer ok: %d residual block, identity error %.3g\n", problem.NumResidualBlocks(),
              round_trip.translation.norm());
  return round_trip.translation.norm() < 1e-12 && problem.NumResidualBlocks() == 1 ? 0 : 1;
}
