// The quadruped sequence simulator behind `vikd_simulate` (docs/simulator.md): generates a complete
// sequence (IMU, joints, contacts, camera features, ground truth, terrain and foot events) for
// one of the paper's scenarios, deterministically from a seed. docs/simulator.md documents
// every model and parameter.
//
//   sim::SimulatorOptions options;
//   options.urdf = "data/robots/anymal_c_class.urdf";
//   options.scenario.scenario = sim::Scenario::kSlippery;
//   options.scenario.duration_s = 30;
//   const sim::SimulationResult result = sim::Simulate(options);
//   WriteSequence(result.sequence, "out/slippery_30s");
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/io/sequence.h"
#include "vikd/simulation/board_slip.h"
#include "vikd/simulation/gait.h"
#include "vikd/simulation/motion.h"
#include "vikd/simulation/scenario.h"
#include "vikd/simulation/scene.h"
#include "vikd/simulation/sensors.h"

namespace vikd {
namespace sim {

/// Gravity magnitude of the simulated world [m/s²] (the default of docs/conventions.md).
constexpr double kGravity = 9.81;

struct SimulatorOptions {
  ScenarioOptions scenario;
  SensorOptions sensors;
  OutputOptions output;
  std::string urdf;  // robot description (required)
  std::string base_frame = "base";
  std::vector<std::string> feet = {"LF_FOOT", "RF_FOOT", "LH_FOOT", "RH_FOOT"};
  std::string imu_frame = "imu_link";  // URDF link of the IMU; empty: IMU at the base origin
  std::string camera_frame = "depth_camera_front_color_optical_frame";  // URDF link of camera 0
  std::string name;          // sequence name; empty: "<scenario>_<duration>s_seed<seed>"
  std::string command_line;  // recorded in sequence.yaml's description when set
  /// Keep per-sample truth (feet in W, noise-free joints and IMU). Costs memory on long runs.
  bool keep_sample_truth = true;
  /// Called with the fraction of the simulation done (0 to 1, non-decreasing, about every 1 %
  /// of the IMU-rate channels and then of the camera frames; 1 at the end) for a progress
  /// display; empty: none. It does not change the result.
  std::function<void(double fraction)> progress;
  bool IsValid(std::string* why) const;
};

/// The noise-free origin of one row of sequence.features.
struct FeatureTruth {
  int landmark = -1;                                  // index into Scene::landmarks
  Eigen::Vector2d uv_true = Eigen::Vector2d::Zero();  // exact projection (before noise)
  bool outlier = false;                               // uv replaced by a random pixel
};

struct SimulationStats {
  double distance_m = 0.0;  // horizontal path length of the base in [0, duration]
  double max_speed_mps = 0.0;
  double min_height_m = 0.0, max_height_m = 0.0;  // ground elevation under the base
  int num_stances = 0;
  int num_slips = 0;
  int num_board_slips = 0;  // slides of the whole robot (board_slip.h)
  int num_pillars = 0;      // pillars placed in the lab room (scene.h AddPillars)
  int num_sinks = 0;
  int num_stands = 0;
  int ik_failures = 0;               // samples where IK missed its 1e-9 m tolerance
  double max_ik_error_m = 0.0;       // worst |FK(q) − target|
  double first_ik_failure_s = -1.0;  // time and foot of the first IK failure (−1: none)
  std::string first_ik_failure_foot;
  int64_t num_features = 0;
  int64_t num_tracks = 0;
  int num_frames = 0;
  double blackout_s = 0.0;
  double wall_time_s = 0.0;
};

struct SimulationTruth {
  MotionPlan plan;
  Scene scene;
  GaitPlan gait;  // includes the analytic base trajectory
  // Board slips: the true base is gait.base carried by this offset (board_slip.h).
  BoardDrift drift;
  Eigen::Isometry3d T_B_I = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_B_C = Eigen::Isometry3d::Identity();
  std::vector<Eigen::VectorXd> ik_seeds;  // per leg
  // Per IMU sample (empty unless keep_sample_truth): true foot positions (of the point the
  // kinematics measure: the centre of a rounded foot) and velocities in W,
  // stance flags, joint angles and rates before noise, and the ideal IMU (exact kinematics: no
  // bias, noise or vibration).
  std::vector<std::vector<Eigen::Vector3d>> feet_W;    // [leg][sample]
  std::vector<std::vector<Eigen::Vector3d>> feet_v_W;  // [leg][sample]
  std::vector<std::vector<uint8_t>> in_stance;         // [leg][sample]
  std::vector<JointState> joints;
  std::vector<ImuSample> imu;
  std::vector<FeatureTruth> features;  // parallel to Sequence::features
  SimulationStats stats;
};

struct SimulationResult {
  Sequence sequence;  // what vikd_simulate writes
  SimulationTruth truth;
};

/// Runs the simulation. Throws InputError for invalid options (field named) or a robot the
/// simulator cannot use (URDF errors, missing IMU/camera link, feet not below the base).
SimulationResult Simulate(const SimulatorOptions& options);

}  // namespace sim
}  // namespace vikd
