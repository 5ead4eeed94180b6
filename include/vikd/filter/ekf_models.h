// The filter's models as plain functions with Jacobians (no state, no Ceres), in the error
// state of docs/conventions.md: δx = [δθ, δp, δv, δb_a, δb_g] (15), with the right
// perturbation R = R̂ Exp(δθ) and additive p, v, b_a, b_g.
//
// IMU step (inputs held over dt: ω̄ and f̄ bias-corrected, R the orientation at the start):
//   R' = R Exp(ω̄ dt),  a_W = R f̄ + g_W,  p' = p + v dt + ½ a_W dt²,  v' = v + a_W dt.
// Its error transition Φ (exact to first order for the step):
//   δθ' = Exp(ω̄ dt)ᵀ δθ − Jr(ω̄ dt) dt δb_g
//   δv' = δv − R [f̄]× dt δθ − R dt δb_a
//   δp' = δp + dt δv − ½ R [f̄]× dt² δθ − ½ R dt² δb_a
// and the discrete process noise of white gyro/accelerometer noise (densities σ_g, σ_a) and
// bias random walks (σ_bg, σ_ba): Q_θθ = σ_g² dt I, Q_vv = σ_a² dt I, Q_pv = ½ σ_a² dt² I,
// Q_pp = ⅓ σ_a² dt³ I (continuous white noise integrated over the step), Q_ba = σ_ba² dt I, Q_bg =
// σ_bg² dt I.
//
// Leg velocity (the velocity of I in I that legs/ measures): h = R_W_Iᵀ v_W_I, with
//   ∂h/∂δθ = [R̂ᵀ v̂]×,  ∂h/∂δv = R̂ᵀ.
//
// Learned displacement between a stochastic clone (R_i, p_i) of the pose at t_i and the position
// p_j at t_j (docs/learning.md §1): h = Rz(ψ(R_i))ᵀ (p_j − p_i), the smoother's residual model
// (learning/displacement_measurement.h) with unit σ, so the two share one implementation. Its
// Jacobians in the clone's error [δθ_i, δp_i] (R_i = R̂_i Exp(δθ_i)) and in δp_j are the stored-
// coordinate Jacobians of that model times the quaternion's right-perturbation Jacobian.
#pragma once

#include <Eigen/Core>

#include "vikd/core/types.h"
#include "vikd/imu/imu_params.h"

namespace vikd {

constexpr int kEkfDim = 15;
constexpr int kEkfTheta = 0, kEkfP = 3, kEkfV = 6, kEkfBa = 9, kEkfBg = 12;
using EkfMatrix = Eigen::Matrix<double, kEkfDim, kEkfDim>;
using EkfVector = Eigen::Matrix<double, kEkfDim, 1>;

/// The IMU step above on `state` (time advanced by dt); Φ and Q optional.
void EkfImuStep(const Eigen::Vector3d& gyro_mean, const Eigen::Vector3d& accel_mean, double dt,
                const ImuNoiseParams& params, NavState* state, EkfMatrix* Phi, EkfMatrix* Q);

/// state ⊞ δx (right perturbation on the rotation).
NavState EkfBoxPlus(const NavState& state, const EkfVector& dx);
/// a ⊟ b, the inverse of EkfBoxPlus: b ⊞ (a ⊟ b) = a.
EkfVector EkfBoxMinus(const NavState& a, const NavState& b);

/// h = R_W_Iᵀ v_W_I and its 3 × 15 Jacobian in the error state.
Eigen::Vector3d PredictImuFrameVelocity(const NavState& state,
                                        Eigen::Matrix<double, 3, kEkfDim>* H);

/// h = Rz(ψ(R_i))ᵀ (p_j − p_i) and its Jacobians in the clone's error [δθ_i, δp_i] (3 × 6) and
/// in δp_j (3 × 3), either optional. Returns false where the heading of R_i is undefined (pitch
/// ±90°) or an input is not finite.
bool PredictCloneDisplacement(const Eigen::Quaterniond& q_W_Ii, const Eigen::Vector3d& p_W_Ii,
                              const Eigen::Vector3d& p_W_Ij, Eigen::Vector3d* h,
                              Eigen::Matrix<double, 3, 6>* H_clone, Eigen::Matrix3d* H_pj);

}  // namespace vikd
