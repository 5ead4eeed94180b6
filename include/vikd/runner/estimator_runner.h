// Runs one estimator configuration over a logged Sequence (the batch runner's engine).
//
// Leg odometry is computed per joint sample (causal), then IMU and leg measurements are fed to
// the preset's Estimator in time order. Output trajectories are converted from the estimated IMU
// frame to the frame the ground truth describes: T_W_G = T_W_I · T_B_I⁻¹ · T_B_G.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vikd/estimation/displacement_plugin.h"
#include "vikd/estimation/estimator.h"
#include "vikd/estimation/factor_plugin.h"
#include "vikd/estimation/fixed_lag_smoother.h"
#include "vikd/estimation/vision_plugin.h"
#include "vikd/filter/ekf_displacement.h"
#include "vikd/filter/error_state_ekf.h"
#include "vikd/io/sequence.h"
#include "vikd/legs/leg_odometry_runner.h"
#include "vikd/vision/feature_tracker.h"
#include "vikd/vision/keyframe_selector.h"

namespace vikd {

struct EstimatorConfig {
  std::string preset = "FG-IK";
  /// Which estimator runs: the fixed-lag smoother (FG-*) or the error-state EKF (EKF-*).
  enum class Family { kSmoother, kFilter };
  Family family = Family::kSmoother;
  /// Smoother options; the filter takes from them what the two share: init, use_leg_odometry,
  /// leg_velocity_sigma_floor and node_rate_hz (its output rate), so one config file serves
  /// both families.
  SmootherOptions smoother;
  /// The filter's χ² gate on every update (EKF-*).
  double filter_gate_probability = 0.99;
  /// The filter's gate lockout recovery [s] (EkfOptions::gate_recovery_s; 0: none).
  double filter_gate_recovery_s = EkfOptions().gate_recovery_s;
  /// EkfOptions::leg_floor_correlation_s (0: the floor is white per leg update).
  double filter_leg_floor_correlation_s = 0.0;
  /// EKF-IKD, EKF-ID: multiplier of the network's σ² in the filter's displacement update (the
  /// filter's counterpart of the smoother's overlap inflation). 64 is the value of 1, 4, 16, 64,
  /// 256 at which EKF-ID's position NEES was nearest its dimension (2.8) on the validation
  /// seeds, and EKF-IKD lost no APE or RPE against EKF-IK in the geometric mean of any terrain
  /// (docs/estimation.md "The filter").
  double filter_displacement_inflation = 64.0;
  /// EKF-IK, EKF-IKD: estimate the leg velocity bias b_v as the smoother does (prior σ
  /// init_leg_bias_sigma), with this random-walk density [m/s/√s]. Off: on the validation seeds
  /// it lowered the position NEES (soft 224 → 76 at 1e-4) but raised APE and RPE on every
  /// terrain (docs/estimation.md "The filter").
  bool filter_leg_bias = false;
  double filter_leg_bias_random_walk = 1e-4;
  /// Contact and leg-velocity options; contact thresholds come from the calibration.
  LegOdometryOptions leg_odometry;
  double leg_touchdown_debounce_s = 0.0;
  double leg_impact_window_s = 0.03;
  /// Learned displacement (FG-IKD, FG-VIKD, EKF-IKD, EKF-ID): path to the ONNX model
  /// (model.yaml beside it).
  bool use_displacement = false;
  std::string model_path;
  /// The displacement factors: rate, inflation, residual model, gate, oracle (config keys
  /// displacement_*, docs/estimation.md "Configuration file").
  DisplacementPluginOptions displacement;
  /// Visual landmarks (FG-VIK, FG-VIKD): the camera's tracks (features.csv) as reprojection
  /// factors; nodes at the camera's frames (docs/estimation.md "Visual factors"; config keys
  /// vision_*).
  bool use_vision = false;
  VisionPluginOptions vision;
  /// Which camera frames carry nodes: every frame, or the keyframes SelectKeyframes picks
  /// (vision_nodes: frames | keyframes; vision_keyframe_* keys; docs/vision.md "Keyframes").
  /// Frames without a node are not used.
  bool vision_keyframe_nodes = false;
  KeyframeOptions vision_keyframes;
  /// Multiplies calibration.yaml's pixel_noise when the tracks come from the image front-end
  /// (no features.csv): its errors are correlated along a track, which per-observation
  /// independent noise overstates (vision_frontend_noise_scale; docs/vision.md "FG-VIK on
  /// rendered images").
  double vision_frontend_noise_scale = 1.0;
  /// VisionPluginOptions::max_track_observations for the image front-end's tracks (no
  /// features.csv), whose errors are correlated along a track; tracks from features.csv use
  /// vision.max_track_observations (vision_frontend_max_track_observations; docs/estimation.md
  /// "Landmarks in the window").
  int vision_frontend_max_track_observations = 30;
  /// VisionPluginOptions::max_track_span_s for the image front-end's tracks
  /// (vision_frontend_max_track_span_s): 1.5 s, what 30 frames at 20 Hz span, so that keyframe
  /// nodes get segments too (chosen with keyframes on the rendered validation seeds; with a node
  /// at every frame the count ends segments first, docs/estimation.md "Landmarks in the window").
  double vision_frontend_max_track_span_s = 1.5;
  /// The vision plugin's options for the image front-end's tracks: `vision` with
  /// vision_frontend_max_track_observations and vision_frontend_max_track_span_s.
  VisionPluginOptions FrontendVisionOptions() const {
    VisionPluginOptions v = vision;
    v.max_track_observations = vision_frontend_max_track_observations;
    v.max_track_span_s = vision_frontend_max_track_span_s;
    return v;
  }
  /// The image front-end's options (config keys frontend_*; docs/vision.md "Options").
  FeatureTrackerOptions frontend;
  /// Runs the image front-end on its own thread, ahead of the smoother, instead of inline
  /// (frontend_thread). The results are identical; only the wall-clock time differs.
  bool frontend_thread = true;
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
  /// The estimator's named statistics (Estimator::Statistics), plugin counters included.
  EstimatorStatistics statistics;
  LegOdometryStats leg_stats;
  /// Joint position jumps the leg odometry removed (metrics.json leg_encoder_jumps, events).
  std::vector<EncoderJump> encoder_jumps;
  /// Recorded dq against the derivative of q on the leg joints (metrics.json leg_dq_*; a
  /// warning when leg odometry uses dq and they disagree, docs/legs.md "Joint velocity check").
  JointVelocityCheckResult joint_velocity_check;
  /// Every learned-displacement measurement (FG-IKD), with the truth when the sequence has it.
  std::vector<DisplacementRecord> displacement_records;
};

using ProgressCallback = std::function<void(double fraction)>;

/// Builds the plugins of a configuration (learned displacement). Throws InputError for a missing
/// or malformed model.
std::vector<std::unique_ptr<FactorPlugin>> MakePlugins(const EstimatorConfig& config);

/// The filter options of an EKF-* configuration (see EstimatorConfig::smoother).
EkfOptions FilterOptionsOf(const EstimatorConfig& config);
/// The filter's learned-displacement options (rate from displacement_rate_hz, inflation from
/// filter_displacement_inflation).
EkfDisplacementOptions FilterDisplacementOptionsOf(const EstimatorConfig& config);

/// The IMU noise model of a configuration: the calibration's densities times the preset's
/// noise scales.
ImuNoiseParams ImuParamsOf(const ImuCalibration& calibration, const EstimatorConfig& config);

/// Runs `config` over `sequence`. Throws InputError when the sequence lacks what the preset
/// needs (e.g. joints for IK presets, ground truth for kGroundTruth initialization).
RunResult RunEstimator(const Sequence& sequence, const EstimatorConfig& config,
                       const ProgressCallback& progress = nullptr);

/// Writes displacements.csv (docs/formats.md "Run outputs"): one row per learned-displacement
/// measurement. Throws InputError when the file cannot be written.
void WriteDisplacementRecordsCsv(const std::vector<DisplacementRecord>& records,
                                 const std::string& path);

/// Writes states.csv: the smoothed node states in the IMU frame (t_ns, p, q (w x y z), v, b_g,
/// b_a, b_v), one row per node. Throws InputError when the file cannot be written.
void WriteNavStatesCsv(const std::vector<NavState>& states, const std::string& path);

/// T_I_G: pose of the ground-truth frame in I (T_B_I⁻¹ T_B_G).
Eigen::Isometry3d ImuToGroundTruthFrame(const Calibration& calibration);

}  // namespace vikd
