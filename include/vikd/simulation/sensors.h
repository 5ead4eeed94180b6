// Sensor models of the quadruped simulator: IMU, joint encoders, contact probability, camera
// features. docs/simulator.md ("Sensors") gives every formula.
#pragma once

#include <Eigen/Core>
#include <string>

namespace vikd {
namespace sim {

struct ImuSimOptions {
  double rate_hz = 400.0;
  // Kalibr continuous-time densities. Discrete white noise σ = density·√rate; bias random walk
  // σ per step = random_walk·√dt.
  double gyroscope_noise_density = 2.0e-4;      // rad/s/√Hz
  double gyroscope_random_walk = 4.0e-6;        // rad/s²/√Hz
  double accelerometer_noise_density = 1.2e-3;  // m/s²/√Hz
  double accelerometer_random_walk = 1.0e-4;    // m/s³/√Hz
  bool white_noise = true;
  bool bias_random_walk = true;
  // Initial biases: random direction, magnitude uniform in [min, max].
  double min_gyro_bias = 1e-3;  // rad/s
  double max_gyro_bias = 5e-3;
  double min_accel_bias = 0.02;  // m/s²
  double max_accel_bias = 0.1;
  // Touchdown vibration (not in the ground truth by design): after every touchdown a damped
  // sinusoid a·exp(−τ/decay)·sin(2π f τ + φ) along a mostly vertical base-frame direction is
  // added to the specific force, and amplitude·gyro_ratio to the rate about a random axis.
  bool touchdown_vibration = true;
  double vibration_min_hz = 30.0;
  double vibration_max_hz = 80.0;
  double vibration_min_amplitude = 0.3;  // m/s²
  double vibration_max_amplitude = 2.0;
  double vibration_min_decay_s = 0.015;
  double vibration_max_decay_s = 0.04;
  double vibration_gyro_ratio = 0.02;  // rad/s per m/s²
  // Impacts are harder when walking faster: the drawn amplitude is scaled by
  // r0 + (1 − r0)·min(v / reference, 1.5), v the horizontal base speed at touchdown.
  double vibration_reference_speed_mps = 0.8;
  double vibration_rest_fraction = 0.4;  // r0: scale when stepping in place
  bool IsValid(std::string* why) const;
};

struct JointSimOptions {
  double position_noise = 1.0e-3;  // σ [rad] before quantization
  double velocity_noise = 2.0e-2;  // σ [rad/s]
  int encoder_bits = 17;           // quantization step 2π/2^bits; 0 disables quantization
  // σ [rad] of a constant per-joint calibration offset (zero position error), drawn per
  // sequence: the kinematic error that biases every stance of leg odometry. 0 (default): none.
  double encoder_offset_rad = 0.0;
  // Radius [m] of a rounded foot whose centre the kinematics measure and which rolls over the
  // ground in stance (foot_roll.h): the centre moves although the contact point does not.
  // 0 (default): point feet, byte-identical to before.
  double foot_radius_m = 0.0;
  // Optional quasi-static joint torques (tau_ columns): the base's inertial and gravity load
  // m (a_W_B − g_W) shared equally by the stance feet, τ = −Jᵀ F_B per stance leg, 0 for swing
  // legs (leg inertia neglected), plus noise.
  bool torques = false;
  double robot_mass_kg = 50.0;
  double torque_noise = 0.5;  // σ [Nm]
  bool IsValid(std::string* why) const;
};

struct ContactSimOptions {
  double min_touchdown_delay_s = 0.010;  // detection delay after the true touchdown
  double max_touchdown_delay_s = 0.030;
  double min_liftoff_delay_s = 0.005;
  double max_liftoff_delay_s = 0.020;
  double edge_time_s = 0.004;  // tanh time constant of a probability edge
  double noise = 0.02;         // σ of additive noise on the probability (clamped to [0,1])
  double false_contact_probability = 0.02;  // per swing: a short spurious contact
  double dropout_probability = 0.02;        // per stance: a short spurious swing
  double min_misdetection_s = 0.010;
  double max_misdetection_s = 0.040;
  bool IsValid(std::string* why) const;
};

struct CameraSimOptions {
  bool enabled = true;
  double rate_hz = 20.0;
  // ANYmal C front camera-like wide-angle pinhole-radtan (HFOV ≈ 80°).
  int width = 720;
  int height = 540;
  double fx = 430.0, fy = 430.0, cx = 359.5, cy = 269.5;
  Eigen::Vector4d distortion = Eigen::Vector4d(-0.12, 0.02, 2.0e-4, -1.0e-4);
  double pixel_noise = 0.8;        // σ [px]
  double outlier_fraction = 0.02;  // observations replaced by a random pixel
  double min_range_m = 0.3;
  double max_range_m = 15.0;
  double border_px = 4.0;         // features closer to the image border are not tracked
  double min_view_cosine = 0.08;  // landmark surfaces seen at grazing angles are not tracked
  int target_features = 80;       // the tracker tops up to this many tracks per frame
  double mean_track_length_frames = 25.0;  // geometric track-loss hazard 1/mean per frame
  int max_track_length_frames = 100;
  double fade_s = 2.0;  // before/after a blackout the tracked count fades to 25 %
  // Landmark densities of the scene [1/m²].
  double wall_landmark_density = 3.0;
  double floor_landmark_density = 2.0;
  double ceiling_landmark_density = 0.2;
  // Pillars of the lab room (scene.h AddPillars): seen by the camera only (rendered images and
  // feature tracks, which they occlude), kept this far from the walked path [m]. 0 pillars keeps
  // the sequences of a seed as they were before pillars existed.
  int room_pillars = 0;
  double min_pillar_radius_m = 0.12;
  double max_pillar_radius_m = 0.3;
  double pillar_clearance_m = 0.8;
  bool IsValid(std::string* why) const;
};

struct SensorOptions {
  ImuSimOptions imu;
  JointSimOptions joints;
  ContactSimOptions contacts;
  CameraSimOptions camera;
  /// Every noise, bias, vibration, quantization, delay, misdetection and outlier off: sensor
  /// readings are exact functions of the ground truth (for consistency tests).
  static SensorOptions NoiseFree();
  bool IsValid(std::string* why) const;
};

/// Decimal places of the written numbers. The files are rounded this way and so is the
/// in-memory Sequence (so reading the files back gives it exactly); truth stays unrounded.
/// Every resolution is far below the modelled noise.
struct OutputOptions {
  bool round = true;
  int imu_decimals = 6;             // rad/s, m/s²
  int joint_position_decimals = 6;  // rad (quantization step 4.8e-5)
  int joint_velocity_decimals = 4;  // rad/s (noise 2e-2)
  int contact_decimals = 3;
  int pixel_decimals = 2;
  int position_decimals = 6;  // ground truth m, m/s
  int quaternion_decimals = 9;
  int bias_decimals = 8;
  bool IsValid(std::string* why) const;
};

}  // namespace sim
}  // namespace vikd
