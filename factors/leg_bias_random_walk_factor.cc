#include "vikd/factors/leg_bias_random_walk_factor.h"

#include <Eigen/Core>
#include <cmath>
#include <initializer_list>
#include <string>
#include <utility>

#include "vikd/core/error.h"

namespace vikd {

LegBiasRandomWalkFactor::LegBiasRandomWalkFactor(double leg_bias_random_walk, double dt_s)
    : LegBiasRandomWalkFactor(Eigen::Vector3d::Constant(leg_bias_random_walk), dt_s) {}

namespace {

void CheckPositive(const char* factor,
                   std::initializer_list<std::pair<const char*, double>> values) {
  for (const auto& [field, value] : values) {
    if (!std::isfinite(value) || value <= 0.0) {
      throw InputError(factor, 0, field,
                       "expected a finite number > 0, got " + std::to_string(value));
    }
  }
}

}  // namespace

LegBiasRandomWalkFactor::LegBiasRandomWalkFactor(const Eigen::Vector3d& leg_bias_random_walk,
                                                 double dt_s) {
  CheckPositive("LegBiasRandomWalkFactor",
                {{"leg_bias_random_walk", leg_bias_random_walk.minCoeff()},
                 {"leg_bias_random_walk", leg_bias_random_walk.maxCoeff()},
                 {"dt_s", dt_s}});
  w_ = leg_bias_random_walk.cwiseInverse() / std::sqrt(dt_s);
}

bool LegBiasRandomWalkFactor::Evaluate(double const* const* parameters, double* residuals,
                                       double** jacobians) const {
  const Eigen::Map<const Eigen::Vector3d> b_i(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> b_j(parameters[1]);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = w_.cwiseProduct(b_j - b_i);
  if (!r.allFinite()) return false;
  if (jacobians == nullptr) return true;
  for (int k = 0; k < 2; ++k) {
    if (jacobians[k] == nullptr) continue;
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> J(jacobians[k]);
    J = (k == 0 ? -w_ : w_).asDiagonal();
  }
  return true;
}

LegScaleRandomWalkFactor::LegScaleRandomWalkFactor(double leg_scale_random_walk, double dt_s) {
  CheckPositive("LegScaleRandomWalkFactor",
                {{"leg_scale_random_walk", leg_scale_random_walk}, {"dt_s", dt_s}});
  w_ = 1.0 / (leg_scale_random_walk * std::sqrt(dt_s));
}

bool LegScaleRandomWalkFactor::Evaluate(double const* const* parameters, double* residuals,
                                        double** jacobians) const {
  residuals[0] = w_ * (parameters[1][0] - parameters[0][0]);
  if (!std::isfinite(residuals[0])) return false;
  if (jacobians == nullptr) return true;
  if (jacobians[0] != nullptr) jacobians[0][0] = -w_;
  if (jacobians[1] != nullptr) jacobians[1][0] = w_;
  return true;
}

}  // namespace vikd
