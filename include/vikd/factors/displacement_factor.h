// DisplacementFactor: the learned displacement factor (docs/learning.md §10 "The factor").
//
// Connects the poses of node i and node j (t_j − t_i = window of the network, 1 s; at 20 Hz
// nodes it skips 19 nodes). Parameter blocks: pose_i[7], pose_j[7], stored as
// (px, py, pz, qx, qy, qz, qw) with PoseManifold.
//
//   r = diag(exp(−û)) (H_iᵀ (p_j − p_i) − d̂),   H_i = Rz(ψ_i),  ψ_i = atan2(R10, R00) of q_i
//
// d̂, û are the network output for the window [t_i, t_j] (DisplacementMeasurement, û already
// clamped); the residual is whitened, so the Ceres cost ½‖r‖² is the negative log-likelihood of
// N(d̂, diag(exp(2û))) up to a constant. The paper writes R_iᵀ; the network predicts in the
// gravity-aligned heading frame (roll and pitch removed), so H_i is the consistent choice.
//
// Jacobians are analytic and w.r.t. the stored coordinates (3×7 each), see
// vikd/learning/displacement_measurement.h for the derivation: the yaw is written through the
// homogeneous rotation-matrix entries a = w²+x²−y²−z², b = 2(xy+wz), ψ = atan2(b, a), so
// dψ/dq = (a·db/dq − b·da/dq)/(a²+b²). pose_j's quaternion does not enter (zero columns).
//
// Residual models (DisplacementResidualModel, docs/learning.md §10): the heading frame can be
// fixed at the yaw the network input was aligned with (then d r/d q_i = 0 and the factor touches
// positions only), and axes can be dropped (weight 0: zero residual and Jacobian rows).
//
// Pitch guard: when cos(pitch_i) < min_cos_pitch (default 1e-6) the heading is undefined and
// Evaluate returns false (numerical failure; Ceres rejects the step). Non-finite input also
// returns false. Callers should not add the factor for nodes where HeadingWellDefined() fails.
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vikd/factors/tangent_sparsity.h"
#include "vikd/learning/displacement_measurement.h"

namespace vikd {

class DisplacementFactor : public ceres::SizedCostFunction<3, 7, 7>, public TangentSparsity {
 public:
  /// `d_hat` in the heading frame of node i [m], `log_sigma` û [log m] (clamped by the network).
  DisplacementFactor(const Eigen::Vector3d& d_hat, const Eigen::Vector3d& log_sigma,
                     double min_cos_pitch = kDefaultMinHeadingCosPitch);
  explicit DisplacementFactor(const DisplacementMeasurement& measurement,
                              double min_cos_pitch = kDefaultMinHeadingCosPitch);
  DisplacementFactor(const DisplacementMeasurement& measurement,
                     const DisplacementResidualModel& model);

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// pose_j enters through its position only; pose_i too when the heading is fixed.
  uint32_t UsedTangentMask(int block) const override {
    return block == 1 || model_.fixed_heading ? kPosePositionMask : AllTangentCoordinates(6);
  }

  const Eigen::Vector3d& d_hat() const { return d_hat_; }
  const Eigen::Vector3d& log_sigma() const { return log_sigma_; }

 private:
  Eigen::Vector3d d_hat_;
  Eigen::Vector3d log_sigma_;
  DisplacementResidualModel model_;
};

}  // namespace vikd
