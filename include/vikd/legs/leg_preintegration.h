// LegOdometryPreintegration: leg-odometry velocities of I (in I) between two nodes i, j,
// integrated into a relative position in the frame of node i, with a velocity bias b_v
// (Wisth et al., "Preintegrated velocity bias estimation to overcome contact nonlinearities in
// legged robot odometry", ICRA 2020). Plain class, no Ceres coupling; LegOdometryFactor wraps it.
//
// Samples k = 0..n−1, each (ṽ_k, Σ_v,k, ω_k, Δt_k), ω_k the bias-corrected gyro in I:
//   ΔR_i,0 = I,  ΔR_i,k+1 = ΔR_ik Exp(ω_k Δt_k)
//   Δp̃ = Σ_k ΔR_ik (ṽ_k − b̄_v) Δt_k                  (left-point rule, as the samples arrive)
//   Δp(b_v) = Δp̃ + J_bv (b_v − b̄_v),   J_bv = ∂Δp/∂b_v = −Σ_k ΔR_ik Δt_k   (exact: linear in b_v)
// With a leg-odometry scale s (the legs read the horizontal speed short or long by a fraction:
// a rolling foot, docs/estimation.md "Leg odometry scale"), the velocity is ṽ_k + s P ṽ_k − b_v,
// P = diag(1, 1, 0) in I, and
//   Δp(b_v, s) = Δp(b_v) + J_s s,   J_s = ∂Δp/∂s = Σ_k ΔR_ik P ṽ_k Δt_k   (exact: linear in s)
// Covariance of the error state e = (δφ, δp) of (ΔR, Δp), propagated per sample:
//   δφ⁺ = Exp(ω_k Δt_k)ᵀ δφ + Jr(ω_k Δt_k) Δt_k η_g          η_g ~ N(0, σ_g²/Δt_k I)
//   δp⁺ = δp − ΔR_ik [ṽ_k − b̄_v]× Δt_k δφ + ΔR_ik Δt_k η_v,   η_v ~ N(0, Σ_v,k)
// ΣΔp is the position block. Velocity noise is white between samples (per-sample covariance);
// rotation noise enters when a gyro noise density σ_g [rad/s/√Hz] is given (0 disables it).
#pragma once

#include <Eigen/Core>

namespace vikd {

class LegOdometryPreintegration {
 public:
  /// b_v_lin: the velocity-bias linearization point b̄_v. gyroscope_noise_density: σ_g (≥ 0).
  explicit LegOdometryPreintegration(const Eigen::Vector3d& b_v_lin = Eigen::Vector3d::Zero(),
                                     double gyroscope_noise_density = 0.0);

  /// One sample held for dt_s > 0: v_I velocity of I in I [m/s], cov_v its covariance,
  /// omega_I the bias-corrected angular velocity of I [rad/s]. CHECK-fails on dt_s <= 0 or
  /// non-finite input (callers validate data first).
  void Add(const Eigen::Vector3d& v_I, const Eigen::Matrix3d& cov_v, const Eigen::Vector3d& omega_I,
           double dt_s);

  /// Δp̃ at b̄_v, in the frame of node i.
  const Eigen::Vector3d& delta_p() const { return delta_p_; }
  /// Δp(b_v) = Δp̃ + J_bv (b_v − b̄_v).
  Eigen::Vector3d DeltaP(const Eigen::Vector3d& b_v) const;
  /// Δp(b_v, s) = Δp(b_v) + J_s s.
  Eigen::Vector3d DeltaP(const Eigen::Vector3d& b_v, double scale) const;
  /// J_s = ∂Δp/∂s = Σ ΔR_ik P ṽ_k Δt_k.
  const Eigen::Vector3d& d_delta_p_d_scale() const { return d_p_d_scale_; }
  /// ΔR_ij = R_W_Iiᵀ R_W_Ij from the gyro.
  const Eigen::Matrix3d& delta_R() const { return delta_R_; }
  /// ∂Δp/∂b_v = −Σ ΔR_ik Δt_k.
  const Eigen::Matrix3d& d_delta_p_d_bv() const { return d_p_d_bv_; }
  /// Covariance of Δp (3x3) and of the full error state (δφ, δp) (6x6).
  Eigen::Matrix3d covariance() const { return cov_.bottomRightCorner<3, 3>(); }
  const Eigen::Matrix<double, 6, 6>& full_covariance() const { return cov_; }
  const Eigen::Vector3d& b_v_lin() const { return b_v_lin_; }
  double sum_dt() const { return sum_dt_; }
  int num_samples() const { return n_; }

 private:
  Eigen::Vector3d b_v_lin_;
  double gyroscope_noise_density_;
  Eigen::Vector3d delta_p_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d delta_R_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d d_p_d_bv_ = Eigen::Matrix3d::Zero();
  Eigen::Vector3d d_p_d_scale_ = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 6> cov_ = Eigen::Matrix<double, 6, 6>::Zero();
  double sum_dt_ = 0.0;
  int n_ = 0;
};

}  // namespace vikd
