#include "vikd/legs/leg_preintegration.h"

#include <glog/logging.h>

#include <cmath>

#include "vikd/core/so3.h"

namespace vikd {

LegOdometryPreintegration::LegOdometryPreintegration(const Eigen::Vector3d& b_v_lin,
                                                     double gyroscope_noise_density)
    : b_v_lin_(b_v_lin), gyroscope_noise_density_(gyroscope_noise_density) {
  CHECK(b_v_lin.allFinite());
  CHECK(gyroscope_noise_density >= 0.0 && std::isfinite(gyroscope_noise_density));
}

void LegOdometryPreintegration::Add(const Eigen::Vector3d& v_I, const Eigen::Matrix3d& cov_v,
                                    const Eigen::Vector3d& omega_I, double dt_s) {
  CHECK(dt_s > 0.0 && std::isfinite(dt_s)) << "dt " << dt_s;
  CHECK(v_I.allFinite() && cov_v.allFinite() && omega_I.allFinite());
  const Eigen::Vector3d v = v_I - b_v_lin_;
  const Eigen::Vector3d phi = omega_I * dt_s;
  const Eigen::Matrix3d dR = so3::Exp(phi);

  // Covariance first: it uses ΔR_ik before the update.
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Identity();
  A.topLeftCorner<3, 3>() = dR.transpose();
  A.bottomLeftCorner<3, 3>() = -delta_R_ * so3::Skew(v) * dt_s;
  Eigen::Matrix<double, 6, 6> Q = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d B_v = delta_R_ * dt_s;
  Q.bottomRightCorner<3, 3>() = B_v * cov_v * B_v.transpose();
  if (gyroscope_noise_density_ > 0.0) {
    const Eigen::Matrix3d B_g = so3::RightJacobian(phi) * dt_s;
    const double var_g = gyroscope_noise_density_ * gyroscope_noise_density_ / dt_s;
    Q.topLeftCorner<3, 3>() = var_g * B_g * B_g.transpose();
  }
  cov_ = A * cov_ * A.transpose() + Q;
  cov_ = 0.5 * (cov_ + cov_.transpose());

  delta_p_ += delta_R_ * v * dt_s;
  d_p_d_bv_ -= delta_R_ * dt_s;
  d_p_d_scale_ += delta_R_ * Eigen::Vector3d(v_I.x(), v_I.y(), 0.0) * dt_s;
  delta_R_ = delta_R_ * dR;
  sum_dt_ += dt_s;
  ++n_;
}

Eigen::Vector3d LegOdometryPreintegration::DeltaP(const Eigen::Vector3d& b_v) const {
  return delta_p_ + d_p_d_bv_ * (b_v - b_v_lin_);
}

Eigen::Vector3d LegOdometryPreintegration::DeltaP(const Eigen::Vector3d& b_v, double scale) const {
  return DeltaP(b_v) + d_p_d_scale_ * scale;
}

}  // namespace vikd
