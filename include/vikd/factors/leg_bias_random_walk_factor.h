// LegBiasRandomWalkFactor: the leg-odometry velocity bias b_v as a random walk between nodes.
//
// Parameter blocks: leg_bias_i[3], leg_bias_j[3]. Residual (3):
//   r = (b_j − b_i) / (σ_bv √Δt)
// i.e. b_j − b_i ~ N(0, σ_bv² Δt I₃), σ_bv the random-walk density of b_v [m/s/√s = m/s^1.5].
// Jacobians (Euclidean blocks): ∂r/∂b_i = −I/(σ_bv √Δt), ∂r/∂b_j = I/(σ_bv √Δt).
#pragma once

#include <ceres/sized_cost_function.h>

namespace vikd {

class LegBiasRandomWalkFactor : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  /// Throws InputError when the density or dt_s is not a finite number > 0.
  LegBiasRandomWalkFactor(double leg_bias_random_walk, double dt_s);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// 1 / (σ_bv √Δt).
  double sqrt_information() const { return w_; }

 private:
  double w_;
};

}  // namespace vikd
