#include "vikd/estimation/stationary_init.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "vikd/core/so3.h"

namespace vikd {

bool TryStationaryStart(const std::deque<ImuSample>& imu, const InitOptions& init,
                        StationaryStart* start) {
  if (imu.empty()) return false;
  const Timestamp span = FromSeconds(init.stationary_window_s);
  if (imu.back().t_ns - imu.front().t_ns < span) return false;
  Eigen::Vector3d a_mean = Eigen::Vector3d::Zero(), w_mean = Eigen::Vector3d::Zero();
  for (const ImuSample& s : imu) {
    a_mean += s.accel;
    w_mean += s.gyro;
  }
  a_mean /= static_cast<double>(imu.size());
  w_mean /= static_cast<double>(imu.size());
  double var = 0;
  for (const ImuSample& s : imu) var += std::pow(s.accel.norm() - a_mean.norm(), 2);
  const double accel_std = std::sqrt(var / static_cast<double>(imu.size()));
  start->stationary = accel_std <= init.max_accel_std && w_mean.norm() <= init.max_gyro_mean;
  start->warning.clear();
  if (!start->stationary) {
    std::ostringstream os;
    os << "stationary initialization: the IMU does not look stationary over the first "
       << init.stationary_window_s << " s (specific-force std " << accel_std << " m/s², mean rate "
       << w_mean.norm() << " rad/s); initializing anyway";
    start->warning = os.str();
  }
  // At rest R_W_I ã = −g_W = (0, 0, g): align the mean specific force with +z, yaw zero.
  Eigen::Matrix3d R =
      Eigen::Quaterniond::FromTwoVectors(a_mean, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  R = so3::Rz(-so3::Yaw(R)) * R;
  NavState& s = start->state;
  s = NavState();
  s.t_ns = imu.back().t_ns;
  s.q_W_I = Eigen::Quaterniond(R);
  s.b_g = w_mean;
  Eigen::Vector3d sigma = Eigen::Vector3d::Constant(init.gyro_bias_sigma);
  if (start->stationary && init.stationary_gyro_bias_sigma_factor > 0) {
    Eigen::Vector3d w_var = Eigen::Vector3d::Zero();
    for (const ImuSample& x : imu) w_var += (x.gyro - w_mean).cwiseAbs2();
    const double n = static_cast<double>(imu.size());
    const Eigen::Vector3d std_of_mean = (w_var / std::max(n - 1, 1.0) / n).cwiseSqrt();
    sigma = (init.stationary_gyro_bias_sigma_factor * std_of_mean)
                .cwiseMax(init.stationary_gyro_bias_sigma_min)
                .cwiseMin(init.gyro_bias_sigma);
  }
  start->gyro_bias_sigma = sigma;
  return true;
}

}  // namespace vikd
