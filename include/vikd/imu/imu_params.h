// IMU noise model and preintegration options (units: docs/conventions.md; math in docs/imu.md).
//
// Measurement model (docs/imu.md "Model and conventions"), for the IMU frame I:
//   ω̃ = ω_W_I(I) + b_g + η_g,         η_g white, density gyroscope_noise_density
//   ã = R_W_Iᵀ (a_W − g_W) + b_a + η_a, η_a white, density accelerometer_noise_density
//   ḃ_g = η_bg, ḃ_a = η_ba (random walks with the *_random_walk densities)
// with g_W = (0, 0, −gravity_magnitude). Densities are continuous-time (Kalibr's names and
// units); a white noise of density σ_c held over a step dt has variance σ_c²/dt (docs/imu.md).
#pragma once

#include <Eigen/Core>
#include <string>

namespace vikd {

/// How the measurement between two IMU samples (knots) k and k+1 is modelled.
enum class ImuIntegrationScheme {
  /// Forster et al.'s Euler step: sample k held constant over [t_k, t_k+1).
  /// First-order accurate: error O(dt) per unit time.
  kEuler,
  /// Midpoint (trapezoidal) step: ω = ½(ω_k + ω_k+1), a = ½(ΔR_k a_k + ΔR_k+1 a_k+1).
  /// Second-order accurate: error O(dt²) per unit time. Default.
  kMidpoint,
};

struct ImuNoiseParams {
  /// Gyroscope white noise density [rad/s/√Hz]. Must be > 0.
  double gyroscope_noise_density = 2.0e-4;
  /// Gyroscope bias random walk density [rad/s²/√Hz]. Must be > 0.
  double gyroscope_random_walk = 4.0e-6;
  /// Accelerometer white noise density [m/s²/√Hz]. Must be > 0.
  double accelerometer_noise_density = 1.2e-3;
  /// Accelerometer bias random walk density [m/s³/√Hz]. Must be > 0.
  double accelerometer_random_walk = 1.0e-4;
  /// Gravity magnitude g [m/s²], g_W = (0, 0, −g). Must be > 0.
  double gravity_magnitude = 9.81;
  /// Integration scheme between consecutive samples.
  ImuIntegrationScheme scheme = ImuIntegrationScheme::kMidpoint;
  /// Re-integration thresholds: ImuPreintegrator::RepropagateIfNeeded re-integrates from the
  /// stored samples when ‖b_a − b̄_a‖ > reintegration_threshold_ba [m/s²] or
  /// ‖b_g − b̄_g‖ > reintegration_threshold_bg [rad/s], b̄ the linearization bias. Below them
  /// the first-order correction (Forster eq. 44) is used; its error is measured in
  /// docs/imu.md. Must be ≥ 0 (0: re-integrate on any change).
  double reintegration_threshold_ba = 0.05;
  double reintegration_threshold_bg = 0.005;

  /// g_W = (0, 0, −gravity_magnitude).
  Eigen::Vector3d GravityW() const { return Eigen::Vector3d(0.0, 0.0, -gravity_magnitude); }

  /// True when every field is finite and in range; otherwise false and a reason in *why
  /// (may be null).
  bool IsValid(std::string* why) const;
};

}  // namespace vikd
