// ImuFactor: preintegrated IMU measurement between nodes i and j (Forster et al. T-RO 2017).
//
// Parameter blocks: pose_i[7], velocity_i[3], imu_bias_i[6] = (b_a, b_g), pose_j[7],
// velocity_j[3] (docs/conventions.md; pose (px,py,pz, qx,qy,qz,qw), use PoseManifold).
// Residual (9):
//   r_R = Log(ΔR(b_g)ᵀ R_iᵀ R_j)
//   r_v = R_iᵀ (v_j − v_i − g_W Δt) − Δv(b)
//   r_p = R_iᵀ (p_j − p_i − v_i Δt − ½ g_W Δt²) − Δp(b)
//   r   = L⁻¹ [r_R; r_v; r_p],  L Lᵀ = Σ (ImuPreintegrator::covariance()),
// with the first-order bias-corrected ΔR(b), Δv(b), Δp(b) of the preintegrator (Forster eq. 44)
// around its linearization bias b̄. R_i = R(q_i/|q_i|): the residual depends on the rotation
// only, so it is invariant to the scale of the stored quaternions.
//
// Jacobians are the exact derivatives w.r.t. the stored coordinates. With right tangent
// perturbations R → R Exp(δθ) (J⁻¹ = Jr⁻¹(r_R), φ_b = ∂ΔR/∂b_g δb_g):
//   ∂r_R/∂θ_i = −J⁻¹ R_jᵀ R_i,   ∂r_R/∂θ_j = J⁻¹,   ∂r_R/∂b_g = −J⁻¹ Exp(r_R)ᵀ Jr(φ_b) ∂ΔR/∂b_g
//   ∂r_v/∂θ_i = [R_iᵀ(v_j − v_i − g_W Δt)]×,   ∂r_v/∂v_i = −R_iᵀ,  ∂r_v/∂v_j = R_iᵀ,  ∂r_v/∂b =
//   −∂Δv/∂b ∂r_p/∂θ_i = [R_iᵀ(p_j − p_i − v_i Δt − ½ g_W Δt²)]×,  ∂r_p/∂p_i = −R_iᵀ,  ∂r_p/∂p_j =
//   R_iᵀ, ∂r_p/∂v_i = −R_iᵀ Δt,  ∂r_p/∂b = −∂Δp/∂b
// and the rotation columns are mapped to the 4 quaternion coordinates by the exact
//   ∂θ/∂q = (2/|q|) [ŵ I − [û]×, −û]   (q̂ = (û, ŵ) = q/|q|),
// the derivative of θ(q) = Log(q̂₀⁻¹ ⊗ q/|q|) (zero along q, as the residual is scale
// invariant). Derivation: docs/imu.md.
//
// Thread safety: Evaluate only reads the preintegrator. Bias re-integration
// (ImuPreintegrator::RepropagateIfNeeded) is done by the estimator between solves through its
// own non-const pointer, never during Evaluate.
#pragma once

#include <ceres/sized_cost_function.h>

#include <memory>

#include "vikd/imu/preintegration.h"

namespace vikd {

class ImuFactor : public ceres::SizedCostFunction<9, 7, 3, 6, 7, 3> {
 public:
  /// `preintegration` must be non-null and finalized (CHECK; Integrate() finalizes).
  explicit ImuFactor(std::shared_ptr<const ImuPreintegrator> preintegration);

  /// Returns false (numerical failure) for a zero or non-finite quaternion, a preintegrator
  /// that is not finalized (e.g. after a failed re-integration) or a non-finite result.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override;

  /// The residual before whitening, [r_R, r_v, r_p], for diagnostics (NEES, plots). Returns
  /// false like Evaluate.
  bool UnwhitenedResidual(double const* const* parameters,
                          Eigen::Matrix<double, 9, 1>* residual) const;

  const ImuPreintegrator& preintegration() const { return *preintegration_; }

 private:
  std::shared_ptr<const ImuPreintegrator> preintegration_;
};

}  // namespace vikd
