// Stationary start shared by the estimators: from the IMU samples of the first seconds at rest,
// the orientation (gravity along +z of W, yaw zero), the gyro bias and how well it is known.
#pragma once

#include <Eigen/Core>
#include <deque>
#include <string>

#include "vikd/core/types.h"
#include "vikd/estimation/smoother_options.h"

namespace vikd {

struct StationaryStart {
  NavState state;  // at the last sample's time; p = v = 0, b_a = 0
  /// Per-axis sigma of the gyro bias [rad/s]: the standard error of the mean gyro times
  /// init.stationary_gyro_bias_sigma_factor, within [stationary_gyro_bias_sigma_min,
  /// gyro_bias_sigma]; gyro_bias_sigma when the IMU did not look stationary.
  Eigen::Vector3d gyro_bias_sigma = Eigen::Vector3d::Zero();
  bool stationary = true;
  std::string warning;  // set when not stationary (the start is used anyway)
};

/// False while `imu` spans less than init.stationary_window_s; else fills `start`.
bool TryStationaryStart(const std::deque<ImuSample>& imu, const InitOptions& init,
                        StationaryStart* start);

}  // namespace vikd
