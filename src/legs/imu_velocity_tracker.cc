#include "vikd/legs/imu_velocity_tracker.h"

#include <glog/logging.h>

#include <cmath>

#include "vikd/core/so3.h"

namespace vikd {

bool ImuVelocityTrackerOptions::IsValid(std::string* why) const {
  for (double v : {accelerometer_noise_density, gravity_random_walk, initial_velocity_sigma,
                   initial_gravity_sigma, max_coast_s}) {
    if (!(v > 0) || !std::isfinite(v)) {
      if (why) *why = "imu velocity tracker: densities, sigmas and max_coast_s must be > 0";
      return false;
    }
  }
  if (init_samples < 1) {
    if (why) *why = "imu velocity tracker: init_samples must be >= 1";
    return false;
  }
  return true;
}

ImuVelocityTracker::ImuVelocityTracker(const ImuVelocityTrackerOptions& options)
    : options_(options) {
  std::string why;
  CHECK(options_.IsValid(&why)) << why;
  P_.setZero();
  P_.topLeftCorner<3, 3>().diagonal().setConstant(std::pow(options_.initial_velocity_sigma, 2));
  P_.bottomRightCorner<3, 3>().diagonal().setConstant(std::pow(options_.initial_gravity_sigma, 2));
}

void ImuVelocityTracker::AddImu(const ImuSample& sample, const Eigen::Vector3d& gyro_bias) {
  CHECK(!has_previous_ || sample.t_ns > previous_.t_ns) << "IMU samples must increase in time";
  if (!gravity_ready_) {
    // At rest the specific force is −g_I.
    accel_sum_ += sample.accel;
    if (++accel_count_ >= options_.init_samples) {
      g_I_ = -accel_sum_ / accel_count_;
      gravity_ready_ = true;
    }
  } else if (has_previous_) {
    const double dt = DeltaSeconds(previous_.t_ns, sample.t_ns);
    // Midpoint inputs over the interval.
    const Eigen::Vector3d w = 0.5 * (previous_.gyro + sample.gyro) - gyro_bias;
    const Eigen::Vector3d a = 0.5 * (previous_.accel + sample.accel);
    const Eigen::Matrix3d W = so3::Skew(w);
    Eigen::Matrix<double, 6, 6> F = Eigen::Matrix<double, 6, 6>::Identity();
    F.topLeftCorner<3, 3>() -= W * dt;
    F.topRightCorner<3, 3>() = Eigen::Matrix3d::Identity() * dt;
    F.bottomRightCorner<3, 3>() -= W * dt;
    // Gravity is a fixed world vector seen from a rotating frame: rotate it exactly, and use its
    // midpoint with the midpoint specific force.
    const Eigen::Vector3d g_next = so3::Exp(Eigen::Vector3d(-w * dt)) * g_I_;
    const Eigen::Vector3d v_next = v_I_ + (a + 0.5 * (g_I_ + g_next) - w.cross(v_I_)) * dt;
    v_I_ = v_next;
    g_I_ = g_next;
    Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
    Q.topLeftCorner<3, 3>().diagonal().setConstant(
        std::pow(options_.accelerometer_noise_density, 2) * dt);
    Q.bottomRightCorner<3, 3>().diagonal().setConstant(std::pow(options_.gravity_random_walk, 2) *
                                                       dt);
    P_ = F * P_ * F.transpose() + Q;
    if (tracking_ && sample.t_ns - last_update_ns_ > FromSeconds(options_.max_coast_s)) {
      tracking_ = false;
    }
  }
  previous_ = sample;
  has_previous_ = true;
}

bool ImuVelocityTracker::HasPrediction() const { return gravity_ready_ && tracking_; }

void ImuVelocityTracker::Update(Timestamp t_ns, const Eigen::Vector3d& v_I,
                                const Eigen::Matrix3d& cov) {
  if (!gravity_ready_ || !v_I.allFinite() || !cov.allFinite()) return;
  last_update_ns_ = t_ns;
  if (!tracking_) {
    v_I_ = v_I;
    P_.topLeftCorner<3, 3>() = cov;
    P_.topRightCorner<3, 3>().setZero();
    P_.bottomLeftCorner<3, 3>().setZero();
    tracking_ = true;
    ++resets_;
    return;
  }
  // H = [I 0].
  const Eigen::Matrix3d S = P_.topLeftCorner<3, 3>() + cov;
  const Eigen::Matrix<double, 6, 3> K = P_.leftCols<3>() * S.inverse();
  const Eigen::Vector3d innovation = v_I - v_I_;
  const Eigen::Matrix<double, 6, 1> dx = K * innovation;
  v_I_ += dx.head<3>();
  g_I_ += dx.tail<3>();
  // Joseph form (I − KH) P (I − KH)ᵀ + K R Kᵀ keeps P symmetric positive definite.
  Eigen::Matrix<double, 6, 6> IKH = Eigen::Matrix<double, 6, 6>::Identity();
  IKH.leftCols<3>() -= K;
  P_ = IKH * P_ * IKH.transpose() + K * cov * K.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
}

}  // namespace vikd
