// LegOdometryFactor: preintegrated leg-odometry velocities between nodes i and j, with the
// leg-odometry velocity bias b_v of node i (Wisth et al., ICRA 2020).
//
// Parameter blocks: pose_i[7], pose_j[7] = (p_W_I, q_W_I) (docs/conventions.md),
// leg_bias_i[3] = b_v.
// Measurement (LegOdometryPreintegration): Δp̃ = Σ ΔR_ik (ṽ_k − b̄_v) Δt_k in the frame of I_i,
// J_bv = ∂Δp/∂b_v = −Σ ΔR_ik Δt_k, covariance ΣΔp. Residual (3):
//   r = W ( R_iᵀ (p_j − p_i) − Δp̃ − J_bv (b_v − b̄_v) ),   W = ΣΔp^(−1/2) (symmetric root)
// so 0.5‖r‖² is the negative log-likelihood. The model is exactly linear in b_v, so a bias
// update never needs re-integration. The gyro bias is not a block here: ΔR_ik comes from the
// bias-corrected gyro and its errors are part of ΣΔp (rotation noise).
// Jacobians in stored coordinates (R_iᵀ d evaluated as the quaternion sandwich
// d − 2w(u×d) + 2u×(u×d), q_i = (u, w), exact on and off the unit sphere):
//   ∂r/∂p_i = −W R_iᵀ,  ∂r/∂q_i = W ∂(R(q̄_i) d)/∂q̄ · diag(−1,−1,−1,1),  d = p_j − p_i
//   ∂r/∂p_j =  W R_iᵀ,  ∂r/∂q_j = 0,  ∂r/∂b_v = −W J_bv.
// LegOdometryScaleFactor is the same residual with the leg-odometry scale s of node i as a fourth
// block (leg_scale_i[1]; LegOdometryPreintegration's J_s):
//   r = W ( R_iᵀ (p_j − p_i) − Δp̃ − J_bv (b_v − b̄_v) − J_s s ),   ∂r/∂s = −W J_s.
// Prefer it over LegVelocityFactor when nodes are sparse (20–40 Hz) and leg samples dense
// (100–1000 Hz): every sample is used and the velocity noise is averaged (see docs/legs.md).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vikd/factors/tangent_sparsity.h"
#include "vikd/legs/leg_preintegration.h"

namespace vikd {

class LegOdometryFactor : public ceres::SizedCostFunction<3, 7, 7, 3>, public TangentSparsity {
 public:
  /// Throws InputError when the preintegrated covariance is not positive definite (e.g. no
  /// samples were added).
  explicit LegOdometryFactor(const LegOdometryPreintegration& preintegration);

  /// pose_j enters through its position only (∂r/∂q_j = 0).
  uint32_t UsedTangentMask(int block) const override {
    return block == 1 ? kPosePositionMask : AllTangentCoordinates(block == 2 ? 3 : 6);
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const LegOdometryPreintegration& preintegration() const { return pre_; }
  /// W = ΣΔp^(−1/2), WᵀW = ΣΔp⁻¹.
  const Eigen::Matrix3d& sqrt_information() const { return sqrt_info_; }

 private:
  LegOdometryPreintegration pre_;
  Eigen::Matrix3d sqrt_info_;
};

class LegOdometryScaleFactor : public ceres::SizedCostFunction<3, 7, 7, 3, 1>,
                               public TangentSparsity {
 public:
  /// Throws as LegOdometryFactor.
  explicit LegOdometryScaleFactor(const LegOdometryPreintegration& preintegration);

  uint32_t UsedTangentMask(int block) const override {
    return block == 1 ? kPosePositionMask
                      : AllTangentCoordinates(block == 3 ? 1 : (block == 2 ? 3 : 6));
  }
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  const LegOdometryPreintegration& preintegration() const { return pre_; }
  const Eigen::Matrix3d& sqrt_information() const { return sqrt_info_; }

 private:
  LegOdometryPreintegration pre_;
  Eigen::Matrix3d sqrt_info_;
};

}  // namespace vikd
