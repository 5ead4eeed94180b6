// Internal helpers of the imu module (not installed): SO(3) exponential and right Jacobian
// from one sin/cos, and sample checks.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <string>

#include "vikd/core/error.h"
#include "vikd/core/so3.h"
#include "vikd/core/types.h"

// The integration steps are many small fixed-size Eigen expressions; in functions this large
// GCC leaves their assignment loops out of line. Flattening inlines them (~2x faster step,
// docs/RESULTS.md).
#if defined(__GNUC__)
#define VIKD_IMU_FLATTEN __attribute__((flatten))
#else
#define VIKD_IMU_FLATTEN
#endif

namespace vikd {
namespace imu_internal {

/// R = Exp(φ) and, when Jr is not null, the right Jacobian Jr(φ). Taylor series below 1e-5
/// rad (error < 1e-16 there).
inline void ExpAndRightJacobian(const Eigen::Vector3d& phi, Eigen::Matrix3d* R,
                                Eigen::Matrix3d* Jr) {
  const double theta_sq = phi.squaredNorm();
  const Eigen::Matrix3d K = so3::Skew(phi);
  const Eigen::Matrix3d K2 = K * K;
  double a, b, c;  // R = I + a K + b K², Jr = I − b K + c K²
  if (theta_sq < 1e-10) {
    a = 1.0 - theta_sq / 6.0;
    b = 0.5 - theta_sq / 24.0;
    c = 1.0 / 6.0 - theta_sq / 120.0;
  } else {
    const double theta = std::sqrt(theta_sq);
    const double s = std::sin(theta), co = std::cos(theta);
    a = s / theta;
    b = (1.0 - co) / theta_sq;
    c = (theta - s) / (theta_sq * theta);
  }
  *R = Eigen::Matrix3d::Identity() + a * K + b * K2;
  if (Jr != nullptr) *Jr = Eigen::Matrix3d::Identity() - b * K + c * K2;
}

inline bool IsFiniteSample(const ImuSample& s) { return s.gyro.allFinite() && s.accel.allFinite(); }

inline void CheckFiniteSample(const ImuSample& s) {
  if (!IsFiniteSample(s)) {
    throw InputError("imu", 0, "gyro/accel",
                     "sample at t_ns=" + std::to_string(s.t_ns) + " has a non-finite value");
  }
}

}  // namespace imu_internal
}  // namespace vikd
