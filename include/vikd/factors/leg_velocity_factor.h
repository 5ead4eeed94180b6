// LegVelocityFactor: one fused leg-odometry velocity of I (in I) at a node.
//
// Parameter blocks: pose[7] = (p_W_I, q_W_I), velocity[3] = v_W_I, leg_bias[3] = b_v.
// Measurement ṽ_I with covariance Σ_v (LegOdometry). Residual (3):
//   r = W ( R_W_Iᵀ v_W_I − (ṽ_I − b_v) ),   W = Σ_v^(−1/2) (symmetric root)
// Jacobians in stored coordinates (R(q)ᵀ v evaluated as M(q) v, M(q) = I − 2w[u]× + 2[u]×², which
// equals R(q)ᵀ on the unit sphere and is differentiated exactly):
//   ∂r/∂p = 0,  ∂r/∂q = W ∂(M(q) v)/∂q,  ∂r/∂v_W_I = W M(q),  ∂r/∂b_v = W.
// Prefer it when nodes and leg samples coincide (EKF updates, or a smoother with nodes at the
// leg rate), or to tie the velocity block directly; between sparse nodes LegOdometryFactor uses
// all samples (see docs/legs.md).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

namespace vikd {

class LegVelocityFactor : public ceres::SizedCostFunction<3, 7, 3, 3> {
 public:
  /// Throws InputError for a non-finite velocity or a covariance that is not positive definite.
  LegVelocityFactor(const Eigen::Vector3d& v_I_measured, const Eigen::Matrix3d& cov);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const Eigen::Vector3d& measurement() const { return v_I_; }
  const Eigen::Matrix3d& sqrt_information() const { return sqrt_info_; }

 private:
  Eigen::Vector3d v_I_;
  Eigen::Matrix3d sqrt_info_;
};

}  // namespace vikd
