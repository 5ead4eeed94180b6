#include "vikd/factors/displacement_factor.h"

namespace vikd {

DisplacementFactor::DisplacementFactor(const Eigen::Vector3d& d_hat,
                                       const Eigen::Vector3d& log_sigma, double min_cos_pitch)
    : d_hat_(d_hat), log_sigma_(log_sigma) {
  model_.min_cos_pitch = min_cos_pitch;
}

DisplacementFactor::DisplacementFactor(const DisplacementMeasurement& measurement,
                                       double min_cos_pitch)
    : DisplacementFactor(measurement.d, measurement.log_sigma, min_cos_pitch) {}

DisplacementFactor::DisplacementFactor(const DisplacementMeasurement& measurement,
                                       const DisplacementResidualModel& model)
    : d_hat_(measurement.d), log_sigma_(measurement.log_sigma), model_(model) {}

bool DisplacementFactor::Evaluate(double const* const* parameters, double* residuals,
                                  double** jacobians) const {
  double* d_res_d_pose_i = jacobians != nullptr ? jacobians[0] : nullptr;
  double* d_res_d_pose_j = jacobians != nullptr ? jacobians[1] : nullptr;
  return DisplacementResidual(parameters[0], parameters[1], d_hat_, log_sigma_, model_, residuals,
                              d_res_d_pose_i, d_res_d_pose_j);
}

}  // namespace vikd
