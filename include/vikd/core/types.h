// Core measurement and state types shared by every vikd module.
//
// Time is int64 nanoseconds everywhere in data and state (docs/conventions.md); double seconds
// are used only inside the math. Frames follow the naming convention T_A_B (maps points from B
// to A); velocities v_W_I are of I in W, expressed in W.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

namespace vikd {

/// Nanoseconds since an arbitrary epoch (the sensor clock).
using Timestamp = int64_t;

inline double ToSeconds(Timestamp t_ns) { return static_cast<double>(t_ns) * 1e-9; }
inline Timestamp FromSeconds(double t_s) { return static_cast<Timestamp>(std::llround(t_s * 1e9)); }
/// Difference of two timestamps in seconds, exact for spans of up to ~100 days.
inline double DeltaSeconds(Timestamp t_from, Timestamp t_to) {
  return static_cast<double>(t_to - t_from) * 1e-9;
}

/// One IMU sample in the IMU frame I: body rate [rad/s] and specific force [m/s²].
struct ImuSample {
  Timestamp t_ns = 0;
  Eigen::Vector3d gyro = Eigen::Vector3d::Zero();   // ω̃ = ω + b_g + η_g
  Eigen::Vector3d accel = Eigen::Vector3d::Zero();  // ã = R_W_Iᵀ(a_W − g_W) + b_a + η_a
};

/// Whether an estimator can use `sample` after one at `last_t_ns` (or first, when `has_last` is
/// false): finite values and a strictly later time. Estimators drop (and count) the rest, so a
/// sequence built in memory (simulator, bag import) cannot abort them with one bad sample; the
/// file readers reject or drop such samples before (docs/robustness.md).
inline bool ImuSampleUsable(const ImuSample& sample, bool has_last, Timestamp last_t_ns) {
  return sample.gyro.allFinite() && sample.accel.allFinite() &&
         (!has_last || sample.t_ns > last_t_ns);
}

/// Joint encoder sample. Vectors are indexed like the owning JointTable's names.
struct JointState {
  Timestamp t_ns = 0;
  Eigen::VectorXd q;    // [rad] or [m]
  Eigen::VectorXd dq;   // [rad/s] or [m/s]
  Eigen::VectorXd tau;  // [Nm] or [N]; empty when not logged
};

/// Per-foot contact signal: probability in [0,1] or normal force [N] (calibration decides).
struct ContactState {
  Timestamp t_ns = 0;
  Eigen::VectorXd values;  // indexed like the owning ContactTable's foot names
};

/// One tracked feature observation: distorted pixel coordinates.
struct FeatureObservation {
  Timestamp t_ns = 0;
  int camera_id = 0;
  int64_t track_id = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
};

/// One camera image of an EuRoC-layout image folder.
struct CameraFrame {
  Timestamp t_ns = 0;
  int camera_id = 0;
  std::string image_path;  // absolute, or relative to the current directory
};

/// Ground-truth pose of the configured ground-truth frame in W, with optional extras.
struct GroundTruthState {
  Timestamp t_ns = 0;
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_W = Eigen::Quaterniond::Identity();
  bool has_velocity = false;
  Eigen::Vector3d v_W = Eigen::Vector3d::Zero();
  bool has_biases = false;
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();
};

/// Estimated node state (docs/conventions.md): the IMU frame in W plus biases.
struct NavState {
  Timestamp t_ns = 0;
  Eigen::Vector3d p_W_I = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_W_I = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_W_I = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_v = Eigen::Vector3d::Zero();  // leg-odometry velocity bias
  double s_v = 0.0;  // leg-odometry scale (horizontal): v = ṽ + s_v P ṽ − b_v
};

/// A stamped pose of some frame in W (estimator output in the ground-truth frame).
struct PoseSample {
  Timestamp t_ns = 0;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
};

}  // namespace vikd
