// Runs one estimator configuration over a logged Sequence (the batch runner's engine).
//
// Leg odometry is computed per joint sample (causal), then IMU and leg measurements are fed to
// the FixedLagSmoother in time order. Output trajectories are converted from the estimated IMU
// frame to the frame the ground truth describes: T_W_G = T_W_I · T_B_I⁻¹ · T_B_G.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vikd/estimation/factor_plugin.h"
#include "vikd/estimation/fixed_lag_smoother.h"
#include "vikd/io/sequence.h"
#include "vikd/legs/leg_odometry_runner.h"

namespace vikd {

struct EstimatorConfig {
  std::string preset = "FG-IK";
  SmootherOptions smoother;
  /// Contact and leg-velocity options; contact thresholds come from the calibration.
  LegOdometryOptions leg_odometry;
  double leg_touchdown_debounce_s = 0.0;
  double leg_impact_window_s = 0.03;
  /// Learned displacement (FG-IKD, FG-VIKD): path to the ONNX model (model.yaml beside it).
  bool use_displacement = false;
  std::string model_path;
  /// Displacement factors at this rate [Hz], each over the model's window (1 s).
  double displacement_rate_hz = 20.0;
  /// Huber threshold (whitened) on displacement factors; 0 disables.
  double displacement_huber = 0.0;
  /// Covariance inflation for overlapping displacement windows; 0: the overlap count.
  double displacement_overlap_inflation = 0.0;
  /// Multipliers of the calibration's IMU white-noise densities (gyro, accelerometer), for
  /// recordings whose IMU is noisier in motion than at rest (vibration, impacts).
  double imu_gyro_noise_scale = 1.0;
  double imu_accel_noise_scale = 1.0;
  /// Optional initial values for the nodes (IMU frame, time order), matched by nearest time
  /// within 1 ms; used to start a batch reference run from a fixed-lag result.
  std::vector<NavState> initial_guess;
  bool IsValid(std::string* why) const;
};

struct RunResult {
  std::vector<NavState> final_I;    // per-node smoothed states (IMU frame)
  std::vector<NavState> online_I;   // latest node after each update
  std::vector<PoseSample> final_G;  // final_I in the ground-truth frame
  std::vector<PoseSample> online_G;
  std::vector<PoseSample> high_rate_G;  // IMU-rate propagated output, ground-truth frame
  double duration_s = 0.0;              // sequence time processed
  double processing_s = 0.0;            // wall time of the estimator (incl. leg odometry)
  SmootherStats stats;
  LegOdometryStats leg_stats;
  std::vector<std::string> plugin_summaries;
};

using ProgressCallback = std::function<void(double fraction)>;

/// Builds the plugins of a configuration (learned displacement). Throws InputError for a missing
/// or malformed model.
std::vector<std::unique_ptr<FactorPlugin>> MakePlugins(const EstimatorConfig& config);

/// Runs `config` over `sequence`. Throws InputError when the sequence lacks what the preset
/// needs (e.g. joints for IK presets, ground truth for kGroundTruth initialization).
RunResult RunEstimator(const Sequence& sequence, const EstimatorConfig& config,
                       const ProgressCallback& progress = nullptr);

/// T_I_G: pose of the ground-truth frame in I (T_B_I⁻¹ T_B_G).
Eigen::Isometry3d ImuToGroundTruthFrame(const Calibration& calibration);

}  // namespace vikd
