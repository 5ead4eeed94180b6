// Shared fixtures of the filter tests.
#pragma once

#include <Eigen/Geometry>

#include "vikd/core/types.h"

namespace vikd {
namespace testing_ekf {

/// A state away from every special case: rotated about a skew axis, moving, with biases.
inline NavState SomeState() {
  NavState s;
  s.t_ns = 1000000000;
  s.p_W_I = Eigen::Vector3d(1.0, -2.0, 0.5);
  s.q_W_I = Eigen::Quaterniond(Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.2, -0.4, 1).normalized()));
  s.v_W_I = Eigen::Vector3d(0.7, 0.3, -0.1);
  s.b_a = Eigen::Vector3d(0.05, -0.02, 0.03);
  s.b_g = Eigen::Vector3d(0.004, 0.002, -0.003);
  return s;
}

}  // namespace testing_ekf
}  // namespace vikd
