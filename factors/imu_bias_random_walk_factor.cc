#include "vikd/factors/imu_bias_random_walk_factor.h"

#include <cmath>
#include <string>

#include "vikd/core/error.h"

namespace vikd {
namespace {

void CheckPositive(const char* field, double value) {
  if (!std::isfinite(value) || value <= 0.0) {
    throw InputError("ImuBiasRandomWalkFactor", 0, field,
                     "expected a finite number > 0, got " + std::to_string(value));
  }
}

}  // namespace

ImuBiasRandomWalkFactor::ImuBiasRandomWalkFactor(double accelerometer_random_walk,
                                                 double gyroscope_random_walk, double dt_s) {
  CheckPositive("accelerometer_random_walk", accelerometer_random_walk);
  CheckPositive("gyroscope_random_walk", gyroscope_random_walk);
  CheckPositive("dt_s", dt_s);
  const double sqrt_dt = std::sqrt(dt_s);
  w_.head<3>().setConstant(1.0 / (accelerometer_random_walk * sqrt_dt));
  w_.tail<3>().setConstant(1.0 / (gyroscope_random_walk * sqrt_dt));
}

ImuBiasRandomWalkFactor::ImuBiasRandomWalkFactor(const ImuNoiseParams& params, double dt_s)
    : ImuBiasRandomWalkFactor(params.accelerometer_random_walk, params.gyroscope_random_walk,
                              dt_s) {}

bool ImuBiasRandomWalkFactor::Evaluate(double const* const* parameters, double* residuals,
                                       double** jacobians) const {
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> b_i(parameters[0]);
  const Eigen::Map<const Eigen::Matrix<double, 6, 1>> b_j(parameters[1]);
  Eigen::Map<Eigen::Matrix<double, 6, 1>> r(residuals);
  r = w_.cwiseProduct(b_j - b_i);
  if (!r.allFinite()) return false;
  if (jacobians != nullptr) {
    for (int k = 0; k < 2; ++k) {
      if (jacobians[k] == nullptr) continue;
      Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> J(jacobians[k]);
      J.setZero();
      J.diagonal() = k == 0 ? Eigen::Matrix<double, 6, 1>(-w_) : w_;
    }
  }
  return true;
}

}  // namespace vikd
