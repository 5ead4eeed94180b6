// LegBiasRandomWalkFactor: the leg-odometry velocity bias b_v as a random walk between nodes.
//
// Parameter blocks: leg_bias_i[3], leg_bias_j[3]. Residual (3):
//   r = W (b_j − b_i),  W = diag(1 / (σ_a √Δt)), a = x, y, z of I
// i.e. b_j − b_i ~ N(0, diag(σ_a²) Δt), σ_a the random-walk density of b_v along axis a
// [m/s/√s = m/s^1.5] (one density for all axes, or z apart: docs/estimation.md "Leg velocity
// bias"). Jacobians (Euclidean blocks): ∂r/∂b_i = −W, ∂r/∂b_j = W.
//
// LegScaleRandomWalkFactor: the same for the leg-odometry scale s (LegOdometryScaleFactor).
// Blocks leg_scale_i[1], leg_scale_j[1]; r = (s_j − s_i) / (σ_s √Δt), σ_s [1/√s];
// ∂r/∂s_i = −1 / (σ_s √Δt), ∂r/∂s_j = 1 / (σ_s √Δt).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace vikd {

class LegBiasRandomWalkFactor : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  /// Throws InputError when the density or dt_s is not a finite number > 0.
  LegBiasRandomWalkFactor(double leg_bias_random_walk, double dt_s);
  /// Per-axis densities (x, y, z of I).
  LegBiasRandomWalkFactor(const Eigen::Vector3d& leg_bias_random_walk, double dt_s);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// 1 / (σ_a √Δt) per axis.
  const Eigen::Vector3d& sqrt_information() const { return w_; }

 private:
  Eigen::Vector3d w_;
};

class LegScaleRandomWalkFactor : public ceres::SizedCostFunction<1, 1, 1> {
 public:
  /// Throws InputError when the density or dt_s is not a finite number > 0.
  LegScaleRandomWalkFactor(double leg_scale_random_walk, double dt_s);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// 1 / (σ_s √Δt).
  double sqrt_information() const { return w_; }

 private:
  double w_;
};

}  // namespace vikd
