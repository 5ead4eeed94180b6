// ImuVelocityTracker: the IMU-predicted velocity that leg odometry gates each stance leg
// against (slip rejection), when no full state estimator supplies one.
//
// A 6-state linear Kalman filter in the IMU frame I:
//   x = [v_I, g_I]   (velocity of I in I [m/s], gravity in I [m/s²])
//   v̇_I = ã + g_I − ω × v_I,   ġ_I = −ω × g_I + w_g
// with ã the measured specific force and ω the bias-corrected rate. Both equations are linear in x
// for given (ã, ω), so propagation is exact up to the first-order discretization over one IMU
// interval. g_I starts from the mean specific force of the first samples (the robot is assumed
// still, as the smoother's stationary start is) and is corrected by the fused leg velocities; w_g
// (gravity_random_walk) absorbs gyro drift and accelerometer bias. Updates take the fused
// stance-leg velocity with its covariance.
//
// Why a filter rather than the previous fused velocity: a slip ramps up from zero speed, so a
// one-sample-old reference already contains most of the slip; the filter's reference only
// follows legs it accepted and moves by the accelerometer in between.
#pragma once

#include <Eigen/Core>
#include <string>

#include "vikd/core/types.h"

namespace vikd {

struct ImuVelocityTrackerOptions {
  /// Accelerometer white-noise density [m/s²/√Hz] (from the calibration).
  double accelerometer_noise_density = 0.02;
  /// Random walk of g_I [m/s²/√s]: gyro drift and accelerometer bias drift.
  double gravity_random_walk = 0.05;
  /// Initial σ of v_I [m/s] and g_I [m/s²].
  double initial_velocity_sigma = 0.05;
  double initial_gravity_sigma = 0.3;
  /// Samples of specific force averaged for the initial g_I.
  int init_samples = 20;
  /// With no accepted update for this long the tracker re-initializes its velocity from the
  /// next leg measurement (flight phases, long rejections) [s].
  double max_coast_s = 0.25;
  bool IsValid(std::string* why) const;
};

class ImuVelocityTracker {
 public:
  explicit ImuVelocityTracker(const ImuVelocityTrackerOptions& options);

  /// Feeds one IMU sample (strictly increasing times). `gyro_bias` is subtracted from the rate.
  void AddImu(const ImuSample& sample, const Eigen::Vector3d& gyro_bias);

  /// True when the gravity estimate is initialized and the velocity is tracked (not coasting
  /// past max_coast_s): Predicted() is a usable gate reference.
  bool HasPrediction() const;
  const Eigen::Vector3d& v_I() const { return v_I_; }
  Eigen::Matrix3d VelocityCovariance() const { return P_.topLeftCorner<3, 3>(); }
  const Eigen::Vector3d& g_I() const { return g_I_; }

  /// Kalman update with a fused leg velocity of I in I. When the tracker is not tracking
  /// (start, after coasting) it re-initializes v_I from it instead.
  void Update(Timestamp t_ns, const Eigen::Vector3d& v_I, const Eigen::Matrix3d& cov);

  /// Number of re-initializations from a leg velocity (the first one included).
  int resets() const { return resets_; }

 private:
  ImuVelocityTrackerOptions options_;
  Eigen::Vector3d v_I_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d g_I_ = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 6, 6> P_ = Eigen::Matrix<double, 6, 6>::Identity();
  bool has_previous_ = false;
  ImuSample previous_;
  Eigen::Vector3d accel_sum_ = Eigen::Vector3d::Zero();
  int accel_count_ = 0;
  bool gravity_ready_ = false;
  bool tracking_ = false;
  Timestamp last_update_ns_ = 0;
  int resets_ = 0;
};

}  // namespace vikd
