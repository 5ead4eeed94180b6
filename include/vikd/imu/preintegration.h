// IMU preintegration on the manifold (Forster, Carlone, Dellaert, Scaramuzza, T-RO 2017).
//
// Between two node times t_i < t_j the preintegrated measurements are (bias b̄ removed)
//   ΔR_ij = Π_k Exp(ω̄_k dt_k)
//   Δv_ij = Σ_k ā_k dt_k
//   Δp_ij = Σ_k (Δv_ik dt_k + ½ ā_k dt_k²)
// with ω̄_k, ā_k (ā rotated into frame i) given by the integration scheme (imu_params.h). They
// predict the state at t_j from the state at t_i (Forster eq. 33, Δt = t_j − t_i):
//   R_j = R_i ΔR_ij,  v_j = v_i + g_W Δt + R_i Δv_ij,  p_j = p_i + v_i Δt + ½ g_W Δt² + R_i Δp_ij.
// The class also keeps d(ΔR, Δv, Δp)/d(b_a, b_g) for the first-order bias correction
// (Forster eq. 44) and the 9x9 covariance of the error [δφ, δv, δp], where
// ΔR̃ = ΔR Exp(δφ), Δṽ = Δv + δv, Δp̃ = Δp + δp. Math and accuracy: docs/imu.md.
//
// Thread safety: const methods never mutate and may be called concurrently (ImuFactor's
// Evaluate only uses them). Non-const methods (Integrate, Append, Finalize, Repropagate*) must
// not run concurrently with anything else: an estimator calls them between solves.
//
// Errors: bad input (dt ≤ 0, time going backwards, a span not covered by the samples, NaN/Inf
// values) throws vikd::InputError with file "imu" and the offending field; the object is then
// left in the state it had before the failing call (Integrate) or before the failing sample
// (Append).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/imu/imu_params.h"

namespace vikd {

class ImuPreintegrator {
 public:
  using Matrix9d = Eigen::Matrix<double, 9, 9>;
  using Matrix96d = Eigen::Matrix<double, 9, 6>;

  /// Linearization bias b̄ = (b_a, b_g) used while integrating. Params must be valid (CHECK;
  /// validate user configuration with ImuNoiseParams::IsValid first).
  explicit ImuPreintegrator(const ImuNoiseParams& params,
                            const Eigen::Vector3d& b_a_lin = Eigen::Vector3d::Zero(),
                            const Eigen::Vector3d& b_g_lin = Eigen::Vector3d::Zero());

  /// Resets and integrates exactly the span [t_i, t_j] of `samples` (strictly increasing in
  /// time, irregular spacing allowed). Samples inside the span are used as they are; a bound
  /// that falls between two samples gets a linearly interpolated sample. Throws InputError when
  /// t_j ≤ t_i, when the samples do not cover [t_i, t_j] (first sample after t_i or last before
  /// t_j), when timestamps are not strictly increasing or a value is not finite. Finalizes
  /// (IsFinalized() stays false only if Σ were not positive definite; not expected).
  void Integrate(const std::vector<ImuSample>& samples, Timestamp t_i, Timestamp t_j);

  /// Incremental use: clears everything, keeping params and linearization bias.
  void Reset();
  /// Appends one sample (knot). The first knot after Reset() only sets the start time t_i; each
  /// later one integrates the step from the previous knot (dt > 0 required, else InputError).
  /// Call Finalize() before SqrtInformation() / building a factor.
  void Append(const ImuSample& sample);
  /// Computes the square-root information of the current covariance. Throws InputError when
  /// nothing was integrated; returns false when the covariance is not positive definite.
  bool Finalize();
  bool IsFinalized() const { return finalized_; }

  // ---- Bias handling ----
  /// Bias-corrected measurements (Forster eq. 44), first order around b̄:
  ///   ΔR(b) = ΔR̄ Exp(∂ΔR/∂b_g δb_g),  Δv(b) = Δv̄ + ∂Δv/∂b_a δb_a + ∂Δv/∂b_g δb_g,  Δp likewise.
  Eigen::Matrix3d CorrectedDeltaR(const Eigen::Vector3d& b_g) const;
  Eigen::Vector3d CorrectedDeltaV(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) const;
  Eigen::Vector3d CorrectedDeltaP(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) const;
  /// True when ‖b_a − b̄_a‖ or ‖b_g − b̄_g‖ exceeds its re-integration threshold.
  bool NeedsRepropagation(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) const;
  /// Re-integrates from the stored samples with b as the new linearization bias (and
  /// finalizes) when NeedsRepropagation(b); returns whether it did.
  bool RepropagateIfNeeded(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g);
  /// Always re-integrates with the new linearization bias (and finalizes).
  void Repropagate(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g);

  /// Predicts the state at t_j from state_i (its biases are used for the first-order
  /// correction and copied to the result; t_ns of the result is the end time t_j).
  NavState Predict(const NavState& state_i) const;

  // ---- Accessors (values at the linearization bias b̄) ----
  const ImuNoiseParams& params() const { return params_; }
  const Eigen::Vector3d& b_a_lin() const { return b_a_lin_; }
  const Eigen::Vector3d& b_g_lin() const { return b_g_lin_; }
  Timestamp t_start() const { return t_start_; }
  Timestamp t_end() const { return t_end_; }
  /// t_j − t_i [s]; 0 before the second knot.
  double delta_t() const { return delta_t_; }
  /// Number of integration steps (knots − 1).
  int num_steps() const { return knots_.empty() ? 0 : static_cast<int>(knots_.size()) - 1; }
  /// The knots (samples incl. interpolated bounds) kept for re-integration.
  const std::vector<ImuSample>& knots() const { return knots_; }
  const Eigen::Matrix3d& delta_R() const { return delta_R_; }
  const Eigen::Vector3d& delta_v() const { return delta_v_; }
  const Eigen::Vector3d& delta_p() const { return delta_p_; }
  /// Covariance of [δφ, δv, δp] (9x9; rotation first, like ImuFactor's residual).
  const Matrix9d& covariance() const { return covariance_; }
  /// L⁻¹ with L Lᵀ = covariance(), L lower triangular (Cholesky). CHECKs IsFinalized().
  const Matrix9d& SqrtInformation() const;
  /// d[δφ, δv, δp]/d(b_a, b_g) (9x6, rows as the covariance, columns b_a then b_g).
  const Matrix96d& bias_jacobian() const { return d_delta_d_bias_; }
  Eigen::Matrix3d d_R_d_bg() const { return d_delta_d_bias_.block<3, 3>(0, 3); }
  Eigen::Matrix3d d_v_d_ba() const { return d_delta_d_bias_.block<3, 3>(3, 0); }
  Eigen::Matrix3d d_v_d_bg() const { return d_delta_d_bias_.block<3, 3>(3, 3); }
  Eigen::Matrix3d d_p_d_ba() const { return d_delta_d_bias_.block<3, 3>(6, 0); }
  Eigen::Matrix3d d_p_d_bg() const { return d_delta_d_bias_.block<3, 3>(6, 3); }

 private:
  void ResetDeltas();
  void IntegrateStep(const ImuSample& from, const ImuSample& to);

  ImuNoiseParams params_;
  Eigen::Vector3d b_a_lin_;
  Eigen::Vector3d b_g_lin_;
  double gyro_var_c_;   // σ_g² (continuous), per step σ_g²/dt
  double accel_var_c_;  // σ_a²

  std::vector<ImuSample> knots_;
  Timestamp t_start_ = 0;
  Timestamp t_end_ = 0;
  double delta_t_ = 0.0;
  Eigen::Matrix3d delta_R_;
  Eigen::Vector3d delta_v_;
  Eigen::Vector3d delta_p_;
  Matrix9d covariance_;
  Matrix96d d_delta_d_bias_;
  Matrix9d sqrt_information_;
  bool finalized_ = false;
};

/// Linear interpolation of two IMU samples at time t (a.t_ns ≤ t ≤ b.t_ns, a.t_ns < b.t_ns).
ImuSample InterpolateImu(const ImuSample& a, const ImuSample& b, Timestamp t);

/// The knots covering exactly [t_i, t_j]: interpolated bounds plus every sample strictly
/// inside. Throws InputError when t_j ≤ t_i, the span is not covered, timestamps are not strictly
/// increasing (checked over the samples used) or values are not finite.
std::vector<ImuSample> ImuKnotsInSpan(const std::vector<ImuSample>& samples, Timestamp t_i,
                                      Timestamp t_j);

}  // namespace vikd
