// Batch leg odometry over whole logs: contact detection, time association of contacts and gyro
// with the joint samples, then LegOdometry sample by sample. Used by tools, tests and estimators
// that precompute the leg measurements of a sequence.
//
// Association (documented in docs/legs.md):
//  - contacts: zero-order hold, the latest contact sample at or before the joint sample (a
//    contact sample older than `max_contact_age_s` counts as no information: swing);
//  - gyro: linear interpolation of the IMU samples around the joint sample, bias removed; joint
//    samples outside the IMU time range are skipped;
//  - kTorque contacts: the normal force from EstimateFootForce along "up", with up_I the
//    low-passed accelerometer direction (quasi-static tilt; time constant `up_time_constant_s`),
//    or the orientation from `R_W_B_at` when the caller has it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <string>
#include <vector>

#include "vikd/core/types.h"
#include "vikd/legs/contact.h"
#include "vikd/legs/encoder_jumps.h"
#include "vikd/legs/imu_velocity_tracker.h"
#include "vikd/legs/joint_velocity_check.h"
#include "vikd/legs/leg_odometry.h"
#include "vikd/robot/robot_model.h"

namespace vikd {

/// Non-owning views of a sequence's logs (the io module's JointTable / ContactTable columns).
struct LegLogs {
  const std::vector<std::string>* joint_names = nullptr;   // required
  const std::vector<JointState>* joints = nullptr;         // required
  const std::vector<std::string>* contact_feet = nullptr;  // needed unless ContactOptions::kTorque
  const std::vector<ContactState>* contacts = nullptr;
  const std::vector<ImuSample>* imu = nullptr;  // required (gyro)
};

struct LegOdometryRunOptions {
  ContactOptions contact;
  LegOdometryOptions odometry;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero();  // subtracted from the gyro [rad/s]
  double max_contact_age_s = 0.1;
  double up_time_constant_s = 0.5;
  /// Gate every stance leg against an IMU-predicted velocity (ImuVelocityTracker) as well as
  /// against the other legs: with two stance legs (trot, biped) leg-vs-leg disagreement cannot
  /// say which leg slipped, the IMU reference can.
  bool imu_slip_gate = true;
  ImuVelocityTrackerOptions tracker;
  /// Joint position steps the joint velocity does not explain are removed before the
  /// kinematics (encoder_jumps.h).
  EncoderJumpOptions encoder_jumps;
  /// Agreement of the recorded dq with the derivative of q on every leg joint, after the
  /// encoder jumps are removed (joint_velocity_check.h). Diagnostic only: it changes no
  /// measurement.
  JointVelocityCheckOptions joint_velocity_check;
  /// Optional base orientation for kTorque (e.g. from ground truth or an estimator).
  std::function<Eigen::Matrix3d(Timestamp)> R_W_B_at;
  bool IsValid(std::string* why) const;
};

/// Per joint sample: the contact states used (for inspection and tests).
struct LegOdometryRun {
  std::vector<LegVelocityMeasurement> measurements;
  std::vector<Timestamp> sample_t_ns;             // joint samples processed
  std::vector<std::vector<LegContact>> contacts;  // [sample][leg]
  LegOdometryStats stats;
  int imu_tracker_resets = 0;  // times the IMU reference restarted from the legs (1 = start only)
  std::vector<EncoderJump> encoder_jumps;         // found and removed (options.encoder_jumps)
  JointVelocityCheckResult joint_velocity_check;  // columns: every leg chain joint, leg order
};

/// Throws InputError for missing logs or columns (naming the joint or foot); CHECK-fails on
/// invalid options.
LegOdometryRun RunLegOdometry(const RobotModel& robot, const Eigen::Isometry3d& T_B_I,
                              const LegLogs& logs, const LegOdometryRunOptions& options);

}  // namespace vikd
