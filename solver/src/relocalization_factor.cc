#include "lhmap/solver/relocalization_factor.h"

#include "lhmap/solver/costs.h"

namespace lhmap {

RelocalizationError::RelocalizationError(const RelocalizationMeasurement& measurement,
                                         const Rigid3d& body_from_cam)
    : measured_cam_from_map(ToPoseBlock(measurement.cam_from_map)),
      cam_from_body(ToPoseBlock(body_from_cam.Inverse())),
      sqrt_information(SqrtInformation(measurement.covariance)) {}

ceres::ResidualBlockId AddRelocalizationFactor(ceres::Problem* problem, double* map_from_body,
                                               const RelocalizationMeasurement& measurement,
                                               const RelocalizationFactorOptions& options) {
  ceres::LossFunction* loss =
      options.huber_scale > 0.0 ? new ceres::HuberLoss(options.huber_scale) : nullptr;
  return problem->AddResidualBlock(RelocalizationError::Create(measurement, options.body_from_cam),
                                   loss, map_from_body);
}

}  // namespace lhmap
