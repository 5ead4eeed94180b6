// ImuBiasRandomWalkFactor: the IMU biases as random walks between nodes i and j.
//
// Parameter blocks: imu_bias_i[6], imu_bias_j[6], each (b_a, b_g). Residual (6):
//   r = diag(1/(σ_ba √Δt) I₃, 1/(σ_bg √Δt) I₃) (b_j − b_i)
// i.e. b_j − b_i ~ N(0, diag(σ_ba² Δt I₃, σ_bg² Δt I₃)), σ_ba = accelerometer_random_walk
// [m/s³/√Hz], σ_bg = gyroscope_random_walk [rad/s²/√Hz] (continuous-time densities of ḃ).
// Jacobians (Euclidean blocks): ∂r/∂b_i = −W, ∂r/∂b_j = W, W the diagonal above.
#pragma once

#include <ceres/sized_cost_function.h>

#include "vikd/imu/imu_params.h"

namespace vikd {

class ImuBiasRandomWalkFactor : public ceres::SizedCostFunction<6, 6, 6> {
 public:
  /// Throws InputError when dt_s ≤ 0 (or not finite) or a density is not > 0.
  ImuBiasRandomWalkFactor(double accelerometer_random_walk, double gyroscope_random_walk,
                          double dt_s);
  /// Uses params' random-walk densities.
  ImuBiasRandomWalkFactor(const ImuNoiseParams& params, double dt_s);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// Diagonal of the whitening W (6).
  const Eigen::Matrix<double, 6, 1>& sqrt_information_diagonal() const { return w_; }

 private:
  Eigen::Matrix<double, 6, 1> w_;
};

}  // namespace vikd
